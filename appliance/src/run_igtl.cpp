#include "lapnav/appliance/run_igtl.hpp"

#include <algorithm>
#include <cstdio>

#include "lapnav/core/registration/overlay_chain.hpp"

namespace lapnav::appliance {
namespace {

// Why a sample gives no pose to send.
const char* no_pose_why(const core::ToolSample& s, const core::TrackingUpdate& u) {
  if (s.status == core::ToolStatus::partial) return "partly out of volume";
  switch (u.outcome) {
    case core::UpdateOutcome::rejected_gate: return "refused by the pose filter";
    case core::UpdateOutcome::invalid: return "an invalid sample";
    case core::UpdateOutcome::no_pose:
      if (s.status == core::ToolStatus::out_of_volume) return "out of volume";
      if (s.status == core::ToolStatus::disabled) return "disabled";
      return "missing";
    default: return "no full pose";
  }
}

}  // namespace

core::Result<std::unique_ptr<IgtlFeed>> IgtlFeed::start(const SceneConfig& scene, const SceneAssets& assets,
                                                        std::optional<int> port, const hal::Clock& clock) {
  IgtlSettings settings = scene.openigtlink.value_or(IgtlSettings{});
  if (port) settings.server.port = *port;
  auto server = igtl::Server::start(settings.server, clock);
  if (!server) return server.error();
  auto feed = std::unique_ptr<IgtlFeed>(new IgtlFeed(std::move(server.value()), scene, assets));
  feed->image_depth_mm_ = settings.image_depth_mm;
  feed->undistort_ = settings.image_undistorted;
  for (const NamedMesh& m : assets.meshes)  // the planning's shown labels, for GET_POLYDATA
    feed->server().offer_mesh(m.name, m.mesh.mesh.positions_mm, m.mesh.mesh.indices);
  return feed;
}

IgtlFeed::IgtlFeed(std::unique_ptr<igtl::Server> server, const SceneConfig& scene, const SceneAssets& assets)
    : server_(std::move(server)),
      scene_(scene),
      assets_(assets),
      hand_eye_known_(!scene.hand_eye.empty()),
      registration_known_(!scene.registration.empty()),
      image_depth_mm_(100) {}

void IgtlFeed::expect_video(const camera::Negotiated& mode) {
  igtl::VideoForImages video{mode.fourcc, mode.width, mode.height, mode.sizeimage, {}};
  if (assets_.lens.width != 0) {
    video.plane.fx = assets_.lens.fx, video.plane.fy = assets_.lens.fy;
    video.plane.cx = assets_.lens.cx, video.plane.cy = assets_.lens.cy;
    if (undistort_) video.undistort = assets_.lens;
  } else {  // no lens: a plane of 1 mm pixels about the image's centre
    video.plane.fx = video.plane.fy = image_depth_mm_;
    video.plane.cx = (mode.width - 1) / 2.0, video.plane.cy = (mode.height - 1) / 2.0;
  }
  video.plane.depth_mm = image_depth_mm_;
  server_->expect_video(video);
}

void IgtlFeed::sample(bool is_camera, const core::ToolSample& s, const core::TrackingUpdate& u) {
  using core::UpdateOutcome;
  if (u.outcome == UpdateOutcome::out_of_order || u.outcome == UpdateOutcome::duplicate) return;  // no news
  const char* name = is_camera ? kLaparoscopeTransform : kInstrumentTransform;
  // A partly-out-of-volume pose hides the overlay (the gate's partially_out), so it is not good here either.
  const bool good = u.has_state && (u.outcome == UpdateOutcome::accepted || u.outcome == UpdateOutcome::initialised) &&
                    u.state.has_position && u.state.has_orientation && s.status != core::ToolStatus::partial;
  const std::int64_t t = u.has_state ? u.t_ns : s.t_sample_ns;
  if (!good) {
    const char* why = no_pose_why(s, u);
    server_->publish_invalid(name, igtl::StatusCode::not_found, why, t);
    if (is_camera && hand_eye_known_) server_->publish_invalid(kCameraTransform, igtl::StatusCode::not_found, why, t);
    return;
  }
  const core::Pose& T_field_sensor = u.state.T_field_sensor;
  server_->publish_pose(name, T_field_sensor, t);
  if (!is_camera) return;
  if (hand_eye_known_)
    server_->publish_pose(kCameraTransform, core::field_from_camera(T_field_sensor, assets_.T_sensor_camera), t);
  if (registration_known_) server_->publish_pose(kCtTransform, assets_.T_field_ct, t);
}

void IgtlFeed::link(bool up, std::int64_t t_ns) {
  if (up == link_up_) return;
  link_up_ = up;
  if (up) return;  // the next samples tell each tool's state
  for (const char* name : {kLaparoscopeTransform, kCameraTransform, kInstrumentTransform}) {
    if (name == kInstrumentTransform && scene_.instrument.empty()) continue;
    if (name == kCameraTransform && !hand_eye_known_) continue;
    server_->publish_invalid(name, igtl::StatusCode::not_ready, "the tracker's link is down", t_ns);
  }
}

void IgtlFeed::overlay(core::HideReason reason, std::int64_t t_ns) {
  if (reason_ == reason) return;
  reason_ = reason;
  char text[96] = "shown";  // the render thread allocates nothing
  if (reason != core::HideReason::none) {
    const std::string_view why = core::describe(reason);
    std::snprintf(text, sizeof text, "hidden: %.*s", static_cast<int>(why.size()), why.data());
  }
  server_->publish_text(kOverlayStateString, text, t_ns);
}

void IgtlSampleFeed::sample(const core::ToolSample& s) {
  char name[24];
  std::snprintf(name, sizeof name, "%sToTracker", s.tool.data());
  if (std::find(names_.begin(), names_.end(), name) == names_.end()) names_.emplace_back(name);
  if (s.status == core::ToolStatus::ok) {
    server_.publish_pose(name, core::Pose{s.orientation, s.position_mm}, s.t_sample_ns);
    return;
  }
  std::string_view why = core::to_string(s.status);
  if (s.status == core::ToolStatus::out_of_volume) why = "out of volume";
  if (s.status == core::ToolStatus::partial) why = "partly out of volume";
  server_.publish_invalid(name, igtl::StatusCode::not_found, why, s.t_sample_ns);
}

void IgtlSampleFeed::link(bool up, std::int64_t t_ns) {
  if (up == link_up_) return;
  link_up_ = up;
  if (up) return;
  for (const std::string& name : names_)
    server_.publish_invalid(name, igtl::StatusCode::not_ready, "the tracker's link is down", t_ns);
}

}  // namespace lapnav::appliance
