// What the unit's loop sends its OpenIGTLink peers (run_igtl.hpp), read by the protocol's
// reference implementation: the tools' poses and the chain's transforms while they are good,
// their STATUS, and nothing as if it were good, when they are not.
#include <gtest/gtest.h>
#include <igtlPolyDataMessage.h>
#include <igtlStatusMessage.h>
#include <igtlStringMessage.h>
#include <igtlTransformMessage.h>

#include <map>
#include <set>
#include <thread>

#include "igtl_peer.hpp"
#include "lapnav/appliance/run_igtl.hpp"

namespace lapnav::appliance {
namespace {

core::Pose pose(double x, double angle, Eigen::Vector3d axis) {
  core::Pose p;
  p.translation_mm = {x, 10, -200};
  p.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis.normalized()));
  return p;
}

core::TrackingUpdate good(const core::Pose& p, std::int64_t t) {
  core::TrackingUpdate u;
  u.outcome = core::UpdateOutcome::accepted;
  u.has_state = true;
  u.state.T_field_sensor = p;
  u.state.has_position = u.state.has_orientation = true;
  u.t_ns = t;
  return u;
}

core::Pose matrix_pose(const test::Received& r) {
  auto m = ::igtl::TransformMessage::New();
  EXPECT_TRUE(r.unpack(m));
  ::igtl::Matrix4x4 mx;
  m->GetMatrix(mx);
  Eigen::Matrix4d d;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) d(i, j) = mx[i][j];
  return core::pose_from_matrix(d).value();
}

struct Fixture {
  Fixture() {
    scene.instrument = "0B";
    scene.hand_eye = "hand_eye.yaml";
    scene.registration = "registration.yaml";
    scene.openigtlink = IgtlSettings{};
    scene.openigtlink->server.port = 0;
    assets.T_sensor_camera = pose(5, 0.4, {0, 1, 0});
    assets.T_field_ct = pose(-30, 1.1, {1, 0, 1});
    NamedMesh tumour{"tumour", {}};
    tumour.mesh.mesh.positions_mm = {{1, 2, 3}, {4, 5, 6}, {7, 8, 10}};
    tumour.mesh.mesh.indices = {0, 1, 2};
    assets.meshes.push_back(tumour);
    auto started = IgtlFeed::start(scene, assets, std::nullopt, hal::monotonic_clock());
    EXPECT_TRUE(started);
    feed = std::move(started.value());
    EXPECT_TRUE(peer.connect(feed->server().port()));
    for (int k = 0; k < 300 && feed->server().clients() == 0; ++k)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  // Every message until 300 ms pass without one: (type, name, message).
  std::vector<test::Received> drain() {
    std::vector<test::Received> out;
    while (auto r = peer.next(300)) out.push_back(*r);
    return out;
  }
  SceneConfig scene;
  SceneAssets assets;
  std::unique_ptr<IgtlFeed> feed;
  test::Peer peer;
};

TEST(IgtlFeed, SendsTheSensorTheCameraAndTheRegistrationAtTheSamplesTime) {
  Fixture f;
  core::ToolSample s;
  const core::Pose sensor = pose(40, 0.7, {1, 2, 0});
  f.feed->sample(true, s, good(sensor, 1'000'000'000));
  std::map<std::string, core::Pose> got;
  std::set<std::int64_t> times;
  for (const auto& r : f.drain())
    if (r.type() == "TRANSFORM") got[r.name()] = matrix_pose(r), times.insert(r.wall_ns());
  ASSERT_EQ(got.size(), 3u);
  EXPECT_EQ(times.size(), 1u);  // one measurement time for the three
  const auto near = [](const core::Pose& a, const core::Pose& b) {
    return core::translation_distance_mm(a, b) < 1e-3 && core::rotation_distance_rad(a, b) < 1e-5;
  };
  EXPECT_TRUE(near(got[kLaparoscopeTransform], sensor));
  EXPECT_TRUE(near(got[kCameraTransform], sensor * f.assets.T_sensor_camera));  // eq. 4.16's first links
  EXPECT_TRUE(near(got[kCtTransform], f.assets.T_field_ct));
}

TEST(IgtlFeed, ATrackingFaultStopsTheTransformsAndSaysWhy) {
  Fixture f;
  core::ToolSample s;
  f.feed->sample(false, s, good(pose(1, 0, {0, 0, 1}), 1'000'000'000));
  core::TrackingUpdate rejected = good(pose(90, 0, {0, 0, 1}), 1'025'000'000);
  rejected.outcome = core::UpdateOutcome::rejected_gate;  // the filter's prediction: not a measurement
  f.feed->sample(false, s, rejected);
  core::ToolSample partial;
  partial.status = core::ToolStatus::partial;  // the filter took it; the overlay gate would hide it
  f.feed->sample(false, partial, good(pose(2, 0, {0, 0, 1}), 1'040'000'000));
  core::TrackingUpdate none;
  none.outcome = core::UpdateOutcome::no_pose;
  s.status = core::ToolStatus::out_of_volume;
  s.t_sample_ns = 1'050'000'000;
  f.feed->sample(false, s, none);
  f.feed->link(false, 1'060'000'000);
  std::vector<std::string> seen;
  for (const auto& r : f.drain()) {
    if (r.type() == "TRANSFORM") {
      seen.push_back("TRANSFORM " + r.name());
      continue;
    }
    auto m = ::igtl::StatusMessage::New();
    ASSERT_TRUE(r.unpack(m));
    seen.push_back(r.name() + " " + std::to_string(m->GetCode()) + " " + m->GetStatusString());
  }
  EXPECT_EQ(seen, (std::vector<std::string>{
                      "InstrumentToTracker 1 tracking",
                      "TRANSFORM InstrumentToTracker",
                      "InstrumentToTracker 4 refused by the pose filter",
                      "InstrumentToTracker 4 partly out of volume",
                      "InstrumentToTracker 4 out of volume",
                      "LaparoscopeToTracker 13 the tracker's link is down",
                      "CameraToTracker 13 the tracker's link is down",
                      "InstrumentToTracker 13 the tracker's link is down",
                  }));
}

TEST(IgtlFeed, OffersTheShownLabelsMeshes) {
  Fixture f;
  auto get = ::igtl::GetPolyDataMessage::New();
  get->SetDeviceName("tumour");
  ASSERT_TRUE(f.peer.send(get));
  auto r = f.peer.next_of("POLYDATA");
  ASSERT_TRUE(r);
  auto m = ::igtl::PolyDataMessage::New();
  ASSERT_TRUE(r->unpack(m));
  ASSERT_EQ(m->GetPoints()->GetNumberOfPoints(), 3);
  igtlFloat32 p[3];
  m->GetPoints()->GetPoint(2, p);
  EXPECT_EQ(Eigen::Vector3f(p[0], p[1], p[2]), Eigen::Vector3f(7, 8, 10));
  EXPECT_EQ(m->GetPolygons()->GetNumberOfCells(), 1u);
}

TEST(IgtlFeed, TheOverlaysStateIsSentWhenItChanges) {
  Fixture f;
  f.feed->overlay(core::HideReason::none, 1);
  f.feed->overlay(core::HideReason::none, 2);
  f.feed->overlay(core::HideReason::tracker_link_down, 3);
  std::vector<std::string> texts;
  for (const auto& r : f.drain()) {
    auto m = ::igtl::StringMessage::New();
    ASSERT_TRUE(r.unpack(m));
    EXPECT_EQ(r.name(), kOverlayStateString);
    texts.push_back(m->GetString());
  }
  ASSERT_EQ(texts.size(), 2u);
  EXPECT_EQ(texts[0], "shown");
  EXPECT_EQ(texts[1], "hidden: " + std::string(core::describe(core::HideReason::tracker_link_down)));
}

}  // namespace
}  // namespace lapnav::appliance
