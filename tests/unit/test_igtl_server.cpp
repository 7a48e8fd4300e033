// The unit's OpenIGTLink server on loopback, read by the protocol's reference implementation
// (igtl_peer.hpp): what it sends, what it answers, and what it does with clients that misbehave.
#include <gtest/gtest.h>
#include <igtlCapabilityMessage.h>
#include <igtlImageMessage.h>
#include <igtlPolyDataMessage.h>
#include <igtlStatusMessage.h>
#include <igtlStringMessage.h>
#include <igtlTrackingDataMessage.h>
#include <igtlTransformMessage.h>
#include <igtl_capability.h>
#include <igtl_header.h>
#include <igtl_util.h>
#include <linux/videodev2.h>
#include <string.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "igtl_peer.hpp"
#include "lapnav/igtl/server.hpp"

namespace lapnav::igtl {
namespace {

using test::Peer;
using test::Received;

core::Pose pose_at(double x, double angle) {
  core::Pose p;
  p.translation_mm = {x, -20.5, 310.25};
  p.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(angle, Eigen::Vector3d(1, 2, 3).normalized()));
  return p;
}

// The matrix a TRANSFORM carries, against the pose sent: float precision, 1e-4 mm at 300 mm.
void expect_matrix(const Received& r, const core::Pose& expected) {
  auto m = ::igtl::TransformMessage::New();
  ASSERT_TRUE(r.unpack(m)) << "CRC";
  ::igtl::Matrix4x4 got;
  m->GetMatrix(got);
  const Eigen::Matrix4d want = expected.matrix();
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) EXPECT_NEAR(got[i][j], want(i, j), 1e-4 * std::max(1.0, std::abs(want(i, j))));
}

// The CRC-64 a message's header carries, its last 8 bytes: in host order once the library
// unpacked the header (it converts the bytes in place).
std::uint64_t crc_of(const Received& r) {
  std::uint64_t crc = 0;
  std::memcpy(&crc, static_cast<const std::uint8_t*>(r.header->GetPackPointer()) + 50, sizeof crc);
  return crc;
}

std::unique_ptr<Server> serve(ServerConfig c = {}) {
  c.port = 0;
  auto s = Server::start(c, hal::monotonic_clock());
  EXPECT_TRUE(s) << (s ? "" : s.error().message);
  return s ? std::move(s.value()) : nullptr;
}

// What the server thread does after a client saw its effect (a count after a close) is waited for.
template <class Predicate>
bool within_3_s(Predicate p) {
  for (int k = 0; k < 300 && !p(); ++k) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  return p();
}

void wait_for_clients(const Server& s, int n) {
  within_3_s([&] { return s.clients() == n; });
  ASSERT_EQ(s.clients(), n);
}

TEST(IgtlServer, SendsEachToolsPoseAtItsMeasurementTime) {
  auto server = serve();
  Peer peer;
  ASSERT_TRUE(peer.connect(server->port()));
  wait_for_clients(*server, 1);
  const std::int64_t t_unit = hal::monotonic_clock().now_ns() - 30 * hal::kNsPerMs;  // measured 30 ms ago
  timespec wall{};
  clock_gettime(CLOCK_REALTIME, &wall);
  const std::int64_t wall_now = wall.tv_sec * hal::kNsPerS + wall.tv_nsec;
  server->publish_pose("LaparoscopeToTracker", pose_at(12.5, 0.3), t_unit);
  auto status = peer.next();
  ASSERT_TRUE(status);
  EXPECT_EQ(status->type(), "STATUS");  // the first pose: valid now
  auto s = ::igtl::StatusMessage::New();
  ASSERT_TRUE(status->unpack(s));
  EXPECT_EQ(s->GetCode(), ::igtl::StatusMessage::STATUS_OK);
  auto r = peer.next();
  ASSERT_TRUE(r);
  EXPECT_EQ(r->type(), "TRANSFORM");
  EXPECT_EQ(r->name(), "LaparoscopeToTracker");
  expect_matrix(*r, pose_at(12.5, 0.3));
  // The measurement's time, 30 ms before the wall clock read beside it (within the 5 ms the
  // readings and the offset's own reading may be apart).
  EXPECT_NEAR(static_cast<double>(wall_now - r->wall_ns()) / 1e6, 30, 5);
}

TEST(IgtlServer, AToolWithoutAPoseGetsAStatusAndNoTransform) {
  auto server = serve();
  Peer peer;
  ASSERT_TRUE(peer.connect(server->port()));
  wait_for_clients(*server, 1);
  const std::int64_t t = hal::monotonic_clock().now_ns();
  server->publish_pose("StylusToTracker", pose_at(1, 0), t);
  server->publish_invalid("StylusToTracker", StatusCode::not_found, "out of volume", t + 25'000'000);
  server->publish_invalid("StylusToTracker", StatusCode::not_found, "out of volume", t + 50'000'000);  // no news
  server->publish_pose("StylusToTracker", pose_at(2, 0), t + 75'000'000);
  std::vector<std::string> seen;
  std::vector<int> codes;
  while (auto r = peer.next(500)) {
    seen.push_back(r->type());
    if (r->type() != "STATUS") continue;
    auto s = ::igtl::StatusMessage::New();
    ASSERT_TRUE(r->unpack(s));
    codes.push_back(s->GetCode());
    if (s->GetCode() != ::igtl::StatusMessage::STATUS_OK) {
      EXPECT_STREQ(s->GetStatusString(), "out of volume");
    }
  }
  EXPECT_EQ(seen, (std::vector<std::string>{"STATUS", "TRANSFORM", "STATUS", "STATUS", "TRANSFORM"}));
  EXPECT_EQ(codes, (std::vector<int>{1, 4, 1}));
}

TEST(IgtlServer, ALateClientIsToldEachToolsStateAndTheText) {
  auto server = serve();
  const std::int64_t t = hal::monotonic_clock().now_ns();
  server->publish_invalid("LaparoscopeToTracker", StatusCode::not_ready, "link down", t);
  server->publish_text("OverlayState", "hidden: the tracker's link is down", t);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  Peer peer;
  ASSERT_TRUE(peer.connect(server->port()));
  auto status = peer.next_of("STATUS");
  ASSERT_TRUE(status);
  auto s = ::igtl::StatusMessage::New();
  ASSERT_TRUE(status->unpack(s));
  EXPECT_EQ(s->GetCode(), ::igtl::StatusMessage::STATUS_NOT_READY);
  EXPECT_EQ(status->name(), "LaparoscopeToTracker");
  auto text = peer.next_of("STRING");
  ASSERT_TRUE(text);
  auto m = ::igtl::StringMessage::New();
  ASSERT_TRUE(text->unpack(m));
  EXPECT_STREQ(m->GetString(), "hidden: the tracker's link is down");
}

TEST(IgtlServer, AnswersGetTransformStatusAndCapability) {
  auto server = serve();
  Peer peer;
  ASSERT_TRUE(peer.connect(server->port()));
  wait_for_clients(*server, 1);
  const std::int64_t t = hal::monotonic_clock().now_ns();
  server->publish_pose("LaparoscopeToTracker", pose_at(5, 0.1), t);
  server->publish_invalid("StylusToTracker", StatusCode::not_found, "missing", t);
  ASSERT_TRUE(peer.next_of("TRANSFORM"));

  auto get = ::igtl::GetTransformMessage::New();
  get->SetDeviceName("LaparoscopeToTracker");
  ASSERT_TRUE(peer.send(get));
  auto r = peer.next_of("TRANSFORM");
  ASSERT_TRUE(r);
  expect_matrix(*r, pose_at(5, 0.1));

  auto get_stylus = ::igtl::GetTransformMessage::New();
  get_stylus->SetDeviceName("StylusToTracker");
  ASSERT_TRUE(peer.send(get_stylus));
  auto none = peer.next();
  ASSERT_TRUE(none);
  EXPECT_EQ(none->type(), "STATUS");  // not a TRANSFORM: the stylus has no pose
  EXPECT_EQ(none->name(), "StylusToTracker");

  auto capability = ::igtl::GetCapabilityMessage::New();
  ASSERT_TRUE(peer.send(capability));
  auto c = peer.next_of("CAPABILITY");
  ASSERT_TRUE(c);
  // By the library's C layer, as the server packs it (its CapabilityMessage class leaks).
  igtl_capability_info info;
  igtl_capability_init_info(&info);
  ASSERT_EQ(c->header->GetBodySizeToRead(), static_cast<int>(c->body.size()));
  ASSERT_EQ(crc64(const_cast<std::uint8_t*>(c->body.data()), c->body.size(), 0ULL), crc_of(*c));
  ASSERT_TRUE(igtl_capability_unpack(const_cast<std::uint8_t*>(c->body.data()), &info, c->body.size()));
  std::vector<std::string> types;
  for (igtl_uint32 k = 0; k < info.ntypes; ++k)
    types.emplace_back(reinterpret_cast<const char*>(info.typenames[k]),
                       strnlen(reinterpret_cast<const char*>(info.typenames[k]), 12));
  igtl_capability_free_info(&info);
  for (const char* type : {"TRANSFORM", "STATUS", "STRING", "TDATA", "IMAGE", "POLYDATA"})
    EXPECT_NE(std::find(types.begin(), types.end(), type), types.end()) << type;

  auto status = ::igtl::GetStatusMessage::New();
  ASSERT_TRUE(peer.send(status));
  std::vector<std::string> names;
  for (int k = 0; k < 3; ++k)
    if (auto m = peer.next_of("STATUS")) names.push_back(m->name());
  EXPECT_EQ(names, (std::vector<std::string>{"LaparoscopeToTracker", "StylusToTracker", "Tracker"}));
}

TEST(IgtlServer, AnswersGetPolyDataWithTheNamedMesh) {
  auto server = serve();
  const std::vector<Eigen::Vector3f> points{{0, 0, 0}, {10, 0, 0}, {0, 12.5f, 0}, {0, 0, -7}};
  const std::vector<std::uint32_t> triangles{0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
  server->offer_mesh("portal vein", points, triangles);
  server->offer_mesh("tumour", std::span(points).first(3), std::span(triangles).first(3));
  Peer peer;
  ASSERT_TRUE(peer.connect(server->port()));
  auto get = ::igtl::GetPolyDataMessage::New();
  get->SetDeviceName("portal vein");
  ASSERT_TRUE(peer.send(get));
  auto r = peer.next_of("POLYDATA");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->name(), "portal vein");
  auto m = ::igtl::PolyDataMessage::New();
  ASSERT_TRUE(r->unpack(m));
  ASSERT_EQ(m->GetPoints()->GetNumberOfPoints(), 4);
  for (int k = 0; k < 4; ++k) {
    igtlFloat32 p[3];
    m->GetPoints()->GetPoint(static_cast<unsigned>(k), p);
    EXPECT_EQ(Eigen::Vector3f(p[0], p[1], p[2]), points[k]) << k;
  }
  ASSERT_EQ(m->GetPolygons()->GetNumberOfCells(), 4u);
  for (unsigned k = 0; k < 4; ++k) {
    igtlUint32 cell[3];
    ASSERT_EQ(m->GetPolygons()->GetCellSize(k), 3u);
    m->GetPolygons()->GetCell(k, cell);
    EXPECT_EQ((std::array<std::uint32_t, 3>{cell[0], cell[1], cell[2]}),
              (std::array<std::uint32_t, 3>{triangles[3 * k], triangles[3 * k + 1], triangles[3 * k + 2]}));
  }
  auto all = ::igtl::GetPolyDataMessage::New();  // no name: every mesh
  ASSERT_TRUE(peer.send(all));
  std::vector<std::string> names;
  for (int k = 0; k < 2; ++k)
    if (auto p = peer.next_of("POLYDATA")) names.push_back(p->name());
  EXPECT_EQ(names, (std::vector<std::string>{"portal vein", "tumour"}));
  auto unknown = ::igtl::GetPolyDataMessage::New();
  unknown->SetDeviceName("hepatic vein");
  ASSERT_TRUE(peer.send(unknown));
  auto none = peer.next();
  ASSERT_TRUE(none);
  EXPECT_EQ(none->type(), "STATUS");
  EXPECT_EQ(none->name(), "hepatic vein");
}

TEST(IgtlServer, StartsAndStopsTrackingDataAtTheResolutionAsked) {
  auto server = serve();
  Peer peer;
  ASSERT_TRUE(peer.connect(server->port()));
  wait_for_clients(*server, 1);
  auto start = ::igtl::StartTrackingDataMessage::New();
  start->SetResolution(100);
  ASSERT_TRUE(peer.send(start));
  auto rts = peer.next_of("RTS_TDATA");
  ASSERT_TRUE(rts);
  // 1 s of poses at 200 Hz: TDATA at most every 100 ms, so 9 to 11 of them.
  std::atomic<bool> done{false};
  std::thread tracker([&] {
    const std::int64_t t0 = hal::monotonic_clock().now_ns();
    for (int k = 0; k < 200; ++k) {
      server->publish_pose("LaparoscopeToTracker", pose_at(k, 0), t0 + k * 5'000'000);
      server->publish_pose("StylusToTracker", pose_at(-k, 0), t0 + k * 5'000'000);
      hal::monotonic_clock().sleep_until_ns(t0 + (k + 1) * 5'000'000);
    }
    done = true;
  });
  int tdata = 0;
  std::vector<std::int64_t> times;
  while (!done || tdata == 0) {
    auto r = peer.next(300);
    if (!r) break;
    if (r->type() != "TDATA") continue;
    auto m = ::igtl::TrackingDataMessage::New();
    ASSERT_TRUE(r->unpack(m));
    EXPECT_TRUE(tdata == 0 || m->GetNumberOfTrackingDataElements() == 2);  // the first may precede the stylus's
    ++tdata;
    times.push_back(r->wall_ns());
  }
  tracker.join();
  EXPECT_GE(tdata, 8);
  EXPECT_LE(tdata, 11);
  // Each TDATA carries its newest pose's time: 100 ms apart, less up to a pose period each side
  // when the tracker's thread was late.
  for (std::size_t k = 1; k < times.size(); ++k) EXPECT_GE(times[k] - times[k - 1], 80'000'000) << k;
  auto stop = ::igtl::StopTrackingDataMessage::New();
  ASSERT_TRUE(peer.send(stop));
  ASSERT_TRUE(peer.next_of("RTS_TDATA"));
  server->publish_pose("LaparoscopeToTracker", pose_at(0, 0), hal::monotonic_clock().now_ns());
  ASSERT_TRUE(peer.next_of("TRANSFORM"));
  EXPECT_FALSE(peer.next_of("TDATA", 300));
}

TEST(IgtlServer, DropsAClientWhoseInputIsNotOpenIgtLink) {
  ServerConfig c;
  c.stall_timeout_ns = 300 * hal::kNsPerMs;
  auto server = serve(c);
  struct Case {
    const char* what;
    std::vector<std::uint8_t> bytes;
  };
  const std::vector<std::uint8_t> stt(36, 0);
  const std::vector<Case> cases{
      {"a wrong CRC", test::raw_message("STT_TDATA", "peer", stt, [](igtl_header& h) { h.crc ^= 1; })},
      {"a body size that lies (more than the type has)",
       test::raw_message("GET_STATUS", "peer", std::vector<std::uint8_t>(400))},
      {"a body size that lies (bytes never sent)",
       [&] {
         auto b = test::raw_message("STT_TDATA", "peer", stt);
         b.resize(b.size() - 10);
         return b;
       }()},
      {"an unknown type", test::raw_message("HELLO", "peer", {})},
      {"a protocol version the unit does not speak",
       test::raw_message("GET_STATUS", "peer", {}, [](igtl_header& h) { h.version = 9; })},
      {"text, not a header", std::vector<std::uint8_t>(200, 'A')},
      {"a flood",
       [] {
         std::vector<std::uint8_t> b;
         for (int k = 0; k < 600; ++k) {
           const auto one = test::raw_message("GET_CAPABIL", "peer", {});
           b.insert(b.end(), one.begin(), one.end());
         }
         return b;
       }()},
  };
  std::uint64_t dropped = 0;
  for (const Case& k : cases) {
    Peer peer;
    ASSERT_TRUE(peer.connect(server->port()));
    ASSERT_TRUE(peer.send_bytes(k.bytes));
    EXPECT_TRUE(peer.closed_by_server(2000)) << k.what;
    ++dropped;
    EXPECT_TRUE(within_3_s([&] { return server->counters().dropped == dropped; })) << k.what;
  }
  // And a client that behaves is served after them.
  Peer good;
  ASSERT_TRUE(good.connect(server->port()));
  auto get = ::igtl::GetCapabilityMessage::New();
  ASSERT_TRUE(good.send(get));
  EXPECT_TRUE(good.next_of("CAPABILITY"));
}

TEST(IgtlServer, SkipsAMessageTypeItDoesNotTake) {
  auto server = serve();
  Peer peer;
  ASSERT_TRUE(peer.connect(server->port()));
  auto transform = ::igtl::TransformMessage::New();  // a peer pushing its own transform
  transform->SetDeviceName("NeedleToTracker");
  ASSERT_TRUE(peer.send(transform));
  auto get = ::igtl::GetCapabilityMessage::New();
  ASSERT_TRUE(peer.send(get));
  EXPECT_TRUE(peer.next_of("CAPABILITY"));
  EXPECT_EQ(server->counters().dropped, 0u);
}

TEST(IgtlServer, AStalledClientIsDisconnectedAndDelaysNoOne) {
  ServerConfig c;
  c.stall_timeout_ns = 300 * hal::kNsPerMs;
  c.queue_messages = 64;
  c.image_hz = 1000;  // every frame offered
  auto server = serve(c);
  const std::uint32_t w = 640, h = 480;  // 100 images a second: 92 MB/s, more than any socket buffers
  server->expect_video({V4L2_PIX_FMT_RGB24, w, h, w * h * 3, {}});
  Peer stalled, reader;
  ASSERT_TRUE(stalled.connect(server->port()));
  ASSERT_TRUE(reader.connect(server->port()));
  wait_for_clients(*server, 2);
  std::thread tracker([&] {  // 1 s of poses at 1 kHz, and of frames at 100 Hz
    const std::vector<std::uint8_t> rgb(w * h * 3, 128);
    camera::Frame f;
    f.fourcc = V4L2_PIX_FMT_RGB24, f.width = w, f.height = h, f.bytesperline = w * 3, f.data = rgb;
    const std::int64_t t0 = hal::monotonic_clock().now_ns();
    for (int k = 0; k < 1000; ++k) {
      const std::int64_t now = hal::monotonic_clock().now_ns();
      server->publish_pose("LaparoscopeToTracker", pose_at(k, 0), now);
      if (k % 10 == 0) f.t_capture_ns = now, server->offer_frame(f);
      hal::monotonic_clock().sleep_until_ns(t0 + (k + 1) * 1'000'000);
    }
  });
  int transforms = 0, images = 0;
  double last_x = -1;
  while (auto r = reader.next(500)) {
    images += r->type() == "IMAGE";
    if (r->type() != "TRANSFORM") continue;
    auto m = ::igtl::TransformMessage::New();
    ASSERT_TRUE(r->unpack(m));
    ::igtl::Matrix4x4 mx;
    m->GetMatrix(mx);
    EXPECT_GT(mx[0][3], last_x);  // in order
    last_x = mx[0][3];
    ++transforms;
  }
  tracker.join();
  EXPECT_EQ(transforms, 1000);  // the reader lost nothing
  EXPECT_EQ(last_x, 999);
  EXPECT_GT(images, 10);  // some frames were still being converted when the next came
  EXPECT_TRUE(within_3_s([&] { return server->counters().stalled == 1; }));
  EXPECT_GT(server->counters().lost, 0u);  // the stalled one's queue, before it went
  wait_for_clients(*server, 1);
  EXPECT_EQ(server->counters().notes_lost, 0u);
}

TEST(IgtlServer, RefusesClientsOverItsLimitAndSurvivesManyConnects) {
  ServerConfig c;
  c.max_clients = 2;
  auto server = serve(c);
  Peer a, b, extra;
  ASSERT_TRUE(a.connect(server->port()));
  ASSERT_TRUE(b.connect(server->port()));
  wait_for_clients(*server, 2);
  ASSERT_TRUE(extra.connect(server->port()));  // TCP accepts; the server closes it
  EXPECT_TRUE(extra.closed_by_server(2000));
  EXPECT_TRUE(within_3_s([&] { return server->counters().refused == 1; }));
  a.close();
  b.close();
  wait_for_clients(*server, 0);
  for (int k = 0; k < 200; ++k) {
    Peer p;
    ASSERT_TRUE(p.connect(server->port()));
    if (k % 2) {
      auto get = ::igtl::GetStatusMessage::New();
      p.send(get);
    }
  }
  within_3_s([&] { return server->counters().accepted + server->counters().refused == 2 + 1 + 200; });
  wait_for_clients(*server, 0);
  Peer last;
  ASSERT_TRUE(last.connect(server->port()));
  auto get = ::igtl::GetCapabilityMessage::New();
  ASSERT_TRUE(last.send(get));
  EXPECT_TRUE(last.next_of("CAPABILITY"));
  // Every connection was taken: served, or refused while two were still being closed.
  EXPECT_EQ(server->counters().accepted + server->counters().refused, 2u + 1 + 200 + 1);
}

TEST(IgtlServer, RefusesEveryInterfaceWithoutAllowRemote) {
  ServerConfig c;
  c.bind = "0.0.0.0";
  auto refused = Server::start(c, hal::monotonic_clock());
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("openigtlink.bind '0.0.0.0' listens on every interface"), std::string::npos)
      << refused.error().message;
  c.bind = "localhost";
  auto named = Server::start(c, hal::monotonic_clock());
  ASSERT_FALSE(named);
  EXPECT_NE(named.error().message.find("is not an IPv4 address"), std::string::npos);
  c.bind = "0.0.0.0";
  c.allow_remote = true;
  c.port = 0;
  auto allowed = Server::start(c, hal::monotonic_clock());
  ASSERT_TRUE(allowed) << allowed.error().message;
  Peer peer;
  EXPECT_TRUE(peer.connect(allowed.value()->port()));
}

TEST(IgtlServer, SendsTheVideoAsAnImageInTheCamerasFrame) {
  ServerConfig c;
  c.image_hz = 1000;  // every frame offered
  auto server = serve(c);
  const std::uint32_t w = 64, h = 48;
  VideoForImages video{
      V4L2_PIX_FMT_RGB24, w, h, w * h * 3, {.fx = 80, .fy = 82, .cx = 30.5, .cy = 25, .depth_mm = 100}};
  server->expect_video(video);
  Peer peer;
  ASSERT_TRUE(peer.connect(server->port()));
  wait_for_clients(*server, 1);
  std::vector<std::uint8_t> rgb(w * h * 3);
  for (std::size_t k = 0; k < rgb.size(); ++k) rgb[k] = static_cast<std::uint8_t>(k * 7);
  camera::Frame f;
  f.fourcc = V4L2_PIX_FMT_RGB24, f.width = w, f.height = h, f.bytesperline = w * 3;
  f.t_capture_ns = hal::monotonic_clock().now_ns();
  f.data = rgb;
  server->offer_frame(f);
  auto r = peer.next_of("IMAGE");
  ASSERT_TRUE(r);
  auto m = ::igtl::ImageMessage::New();
  ASSERT_TRUE(r->unpack(m));
  int size[3];
  m->GetDimensions(size);
  EXPECT_EQ(size[0], 64);
  EXPECT_EQ(size[1], 48);
  EXPECT_EQ(m->GetNumComponents(), 3);
  EXPECT_EQ(std::memcmp(m->GetScalarPointer(), rgb.data(), rgb.size()), 0);
  // Pixel (i, j) through the image's geometry lands on the camera's ray through (i, j).
  float spacing[3];
  m->GetSpacing(spacing);
  ::igtl::Matrix4x4 mx;
  m->GetMatrix(mx);
  for (auto [i, j] : {std::pair{0, 0}, std::pair{63, 47}, std::pair{30, 25}}) {
    const double di = (i - (w - 1) / 2.0) * spacing[0], dj = (j - (h - 1) / 2.0) * spacing[1];
    const Eigen::Vector3d p(mx[0][0] * di + mx[0][1] * dj + mx[0][3], mx[1][0] * di + mx[1][1] * dj + mx[1][3],
                            mx[2][0] * di + mx[2][1] * dj + mx[2][3]);
    EXPECT_NEAR(video.plane.fx * p.x() / p.z() + video.plane.cx, i, 1e-3);
    EXPECT_NEAR(video.plane.fy * p.y() / p.z() + video.plane.cy, j, 1e-3);
    EXPECT_NEAR(p.z(), 100, 1e-4);
  }
}

TEST(IgtlServer, AClientBehindOnVideoGetsTheNewestFrame) {
  ServerConfig c;
  c.image_hz = 1000;                       // every frame offered
  c.stall_timeout_ns = 30 * hal::kNsPerS;  // behind, not stalled: a sanitizer's build is slow
  auto server = serve(c);
  const std::uint32_t w = 640, h = 480;
  server->expect_video({V4L2_PIX_FMT_RGB24, w, h, w * h * 3, {}});
  Peer peer;
  ASSERT_TRUE(peer.connect(server->port()));
  wait_for_clients(*server, 1);
  std::vector<std::uint8_t> rgb(w * h * 3);
  camera::Frame f;
  f.fourcc = V4L2_PIX_FMT_RGB24, f.width = w, f.height = h, f.bytesperline = w * 3, f.data = rgb;
  for (int k = 1; k <= 60; ++k) {  // 60 frames the client does not read: 55 MB
    std::fill(rgb.begin(), rgb.end(), static_cast<std::uint8_t>(k));
    f.t_capture_ns = hal::monotonic_clock().now_ns();
    server->offer_frame(f);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  // A frame offered while the image thread still packs the last is not taken (the camera never
  // waits); one more, once it is idle, is.
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  std::fill(rgb.begin(), rgb.end(), std::uint8_t{61});
  f.t_capture_ns = hal::monotonic_clock().now_ns();
  server->offer_frame(f);
  std::vector<int> frames;
  while (auto r = peer.next_of("IMAGE", 1000)) {
    auto m = ::igtl::ImageMessage::New();
    ASSERT_TRUE(r->unpack(m));
    frames.push_back(static_cast<const std::uint8_t*>(m->GetScalarPointer())[0]);
  }
  ASSERT_FALSE(frames.empty());
  EXPECT_EQ(frames.back(), 61);                                // the newest
  EXPECT_LT(frames.size(), 20u) << "a backlog of old frames";  // what the sockets hold, and one queued
  EXPECT_TRUE(std::is_sorted(frames.begin(), frames.end()));
}

TEST(IgtlServer, UndistortsTheImageAsOpenCvDoes) {
  ServerConfig c;
  c.image_hz = 1000;
  auto server = serve(c);
  const std::uint32_t w = 160, h = 120;
  core::CameraModel lens;
  lens.width = w, lens.height = h, lens.fx = 150, lens.fy = 152, lens.cx = 79.5, lens.cy = 60.5;
  lens.k1 = -0.32, lens.k2 = 0.12, lens.p1 = 0.001, lens.p2 = -0.0005;
  VideoForImages video{V4L2_PIX_FMT_RGB24, w, h, w * h * 3, {lens.fx, lens.fy, lens.cx, lens.cy, 100}, lens};
  server->expect_video(video);
  Peer peer;
  ASSERT_TRUE(peer.connect(server->port()));
  wait_for_clients(*server, 1);
  cv::Mat src(static_cast<int>(h), static_cast<int>(w), CV_8UC3);
  for (int y = 0; y < src.rows; ++y)  // smooth, so that the two interpolations agree
    for (int x = 0; x < src.cols; ++x)
      src.at<cv::Vec3b>(y, x) = {static_cast<std::uint8_t>(x * 1.5), static_cast<std::uint8_t>(y * 2),
                                 static_cast<std::uint8_t>(128 + 100 * std::sin(x / 9.0) * std::cos(y / 7.0))};
  camera::Frame f;
  f.fourcc = V4L2_PIX_FMT_RGB24, f.width = w, f.height = h, f.bytesperline = w * 3;
  f.t_capture_ns = hal::monotonic_clock().now_ns();
  f.data = {src.data, src.total() * 3};
  server->offer_frame(f);
  auto r = peer.next_of("IMAGE");
  ASSERT_TRUE(r);
  auto m = ::igtl::ImageMessage::New();
  ASSERT_TRUE(r->unpack(m));
  const cv::Mat got(static_cast<int>(h), static_cast<int>(w), CV_8UC3, m->GetScalarPointer());
  const cv::Matx33d K(lens.fx, 0, lens.cx, 0, lens.fy, lens.cy, 0, 0, 1);
  cv::Mat want;
  cv::undistort(src, want, K, std::vector<double>{lens.k1, lens.k2, lens.p1, lens.p2, lens.k3}, K);
  // Where OpenCV found a source pixel inside the capture (its border is black, as ours).
  cv::Mat inside;
  cv::undistort(cv::Mat(src.size(), CV_8UC1, cv::Scalar(255)), inside, K,
                std::vector<double>{lens.k1, lens.k2, lens.p1, lens.p2, lens.k3}, K);
  cv::erode(inside, inside, cv::Mat());  // and a pixel in from its edge, where the two interpolations differ
  cv::Mat difference, channels[3];
  cv::absdiff(got, want, difference);
  cv::split(difference, channels);
  const cv::Mat per_pixel = cv::max(cv::max(channels[0], channels[1]), channels[2]);
  double worst = 0;
  cv::minMaxLoc(per_pixel, nullptr, &worst, nullptr, nullptr, inside);
  EXPECT_GT(cv::countNonZero(inside), static_cast<int>(w * h / 2));
  EXPECT_LE(worst, 3);  // a few levels of 255: both bilinear, from float maps
  cv::Mat moved;
  cv::absdiff(got, src, moved);
  EXPECT_GT(cv::mean(moved)[0], 2);  // and the image did change: undistortion is not the identity here
}

}  // namespace
}  // namespace lapnav::igtl
