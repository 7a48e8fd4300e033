// A tracker served over OpenIGTLink (igtl_tracker.hpp), read from the unit's own server on
// loopback: the transforms it names become samples with their poses and measurement times, a
// STATUS that is not OK a missing tool, and the link supervisor reconnects when the server goes.
#include <gtest/gtest.h>

#include <igtlTransformMessage.h>

#include <cstring>
#include <limits>
#include <thread>

#include "igtl_peer.hpp"
#include "lapnav/emtracker/link_supervisor.hpp"
#include "lapnav/igtl/igtl_tracker.hpp"
#include "lapnav/igtl/server.hpp"

namespace lapnav::igtl {
namespace {

core::Pose pose_at(double x) {
  core::Pose p;
  p.translation_mm = {x, 12.25, -250};
  p.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.3 + x / 100, Eigen::Vector3d(0, 1, 1).normalized()));
  return p;
}

std::unique_ptr<Server> serve(int port) {
  auto s = Server::start({.port = port}, hal::monotonic_clock());
  EXPECT_TRUE(s) << (s ? "" : s.error().message);
  return s ? std::move(s.value()) : nullptr;
}

TEST(IgtlUri, NamesTheTransformsAndRefusesWhatIsWrong) {
  auto c = parse_igtl_uri("igtl://127.0.0.1:18944?transform=StylusToTracker,Probe");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c.value().host, "127.0.0.1");
  EXPECT_EQ(c.value().port, 18944);
  EXPECT_EQ(c.value().transforms, (std::vector<std::string>{"StylusToTracker", "Probe"}));
  EXPECT_EQ(tool_name("StylusToTracker"), "Stylus");
  EXPECT_EQ(tool_name("ToTracker"), "ToTracker");
  for (auto [uri, why] : {std::pair{"igtl://127.0.0.1:18944", "name the transforms"},
                          std::pair{"igtl://127.0.0.1?transform=A", "expected HOST:PORT"},
                          std::pair{"igtl://127.0.0.1:70000?transform=A", "port '70000' is not a TCP port"},
                          std::pair{"igtl://h:1?transform=ABCDEFGHIJKLMNOP", "longer than a tool's 11"},
                          std::pair{"igtl://h:1?speed=3", "unknown parameter 'speed=3'"}}) {
    auto r = parse_igtl_uri(uri);
    ASSERT_FALSE(r) << uri;
    EXPECT_NE(r.error().message.find(why), std::string::npos) << r.error().message;
    EXPECT_EQ(r.error().message.rfind(std::string("'") + uri + "'", 0), 0u) << r.error().message;
  }
}

// Reads until `want` samples came or 3 s passed.
std::vector<core::ToolSample> read_samples(emtracker::LinkSupervisor& link, std::size_t want) {
  std::vector<core::ToolSample> got;
  std::array<core::ToolSample, emtracker::kMaxToolsPerFrame> buf;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(3);
  while (got.size() < want && std::chrono::steady_clock::now() < deadline) {
    const std::size_t n = link.poll(buf);
    got.insert(got.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
  }
  return got;
}

TEST(TransformStream, RefusesBodiesOfTheWrongSizeAndMatricesThatAreNotPoses) {
  TransformStream stream({"AToTracker"});
  emtracker::LinkCounters counters;
  std::array<core::ToolSample, 8> out;
  const auto taken = [&](const std::vector<std::uint8_t>& bytes) {
    stream.add(bytes, 1000);
    auto n = stream.take(out, counters);
    EXPECT_TRUE(n);
    return n ? n.value() : 0;
  };
  EXPECT_EQ(taken(test::raw_message("TRANSFORM", "AToTracker", std::vector<std::uint8_t>(10))), 0u);  // 48 bytes it has
  EXPECT_EQ(taken(test::raw_message("STATUS", "AToTracker", std::vector<std::uint8_t>(40, 'x'))),
            0u);                                                                               // no NUL at its end
  EXPECT_EQ(taken(test::raw_message("TDATA", "Tracker", std::vector<std::uint8_t>(71))), 0u);  // 70 an element
  // A header of protocol version 3 (version 2 of the header): the library makes room for an
  // extended header this body does not have (found by fuzz_igtl_stream).
  EXPECT_EQ(taken(test::raw_message("TDATA", "Tracker", std::vector<std::uint8_t>(70),
                                    [](igtl_header& h) { h.version = 2; })),
            0u);
  EXPECT_EQ(counters.malformed, 4u);
  // A TRANSFORM of NaNs, the library's own packing: a sample without a pose, counted.
  auto nan = ::igtl::TransformMessage::New();
  nan->SetDeviceName("AToTracker");
  ::igtl::Matrix4x4 m;
  ::igtl::IdentityMatrix(m);
  m[0][3] = std::numeric_limits<float>::quiet_NaN();
  nan->SetMatrix(m);
  nan->Pack();
  const auto* p = static_cast<const std::uint8_t*>(nan->GetPackPointer());
  ASSERT_EQ(taken(std::vector<std::uint8_t>(p, p + nan->GetPackSize())), 1u);
  EXPECT_EQ(out[0].status, core::ToolStatus::missing);
  EXPECT_FALSE(out[0].has_pose());
  EXPECT_EQ(counters.malformed, 5u);
  // Not OpenIGTLink at all: an error, the stream cannot be followed.
  stream.add(std::vector<std::uint8_t>(100, 0xff), 2000);
  EXPECT_FALSE(stream.take(out, counters));
}

TEST(IgtlTracker, TakesTheNamedTransformsWithTheirMeasurementTimes) {
  auto server = serve(0);
  IgtlTracker tracker({.port = server->port(), .transforms = {"LaparoscopeToTracker"}}, hal::monotonic_clock());
  emtracker::LinkSupervisor link(tracker, hal::monotonic_clock());
  ASSERT_TRUE(link.connect());
  for (int k = 0; k < 300 && server->clients() == 0; ++k) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  std::vector<std::int64_t> published;
  std::thread unit([&] {
    for (int k = 0; k < 40; ++k) {
      const std::int64_t t = hal::monotonic_clock().now_ns();
      published.push_back(t);
      server->publish_pose("LaparoscopeToTracker", pose_at(k), t);
      server->publish_pose("InstrumentToTracker", pose_at(-k), t);  // not asked for
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    server->publish_invalid("LaparoscopeToTracker", StatusCode::not_found, "out of volume",
                            hal::monotonic_clock().now_ns());
  });
  auto got = read_samples(link, 41);
  unit.join();
  ASSERT_EQ(got.size(), 41u);
  std::int64_t least_delay = INT64_MAX;
  for (int k = 0; k < 40; ++k) {
    const core::ToolSample& s = got[k];
    EXPECT_EQ(s.tool_name(), "Laparoscope");
    ASSERT_EQ(s.status, core::ToolStatus::ok);
    EXPECT_LT((s.position_mm - pose_at(k).translation_mm).norm(), 1e-4);  // a float's precision at 250 mm
    EXPECT_LT(s.orientation.angularDistance(pose_at(k).rotation), 1e-5);
    // The message's time through the clock model: the measurement's plus at most the least
    // delivery delay seen so far (the model's line lies under every arrival), not this arrival.
    least_delay = std::min(least_delay, s.t_receive_ns - published[k]);
    EXPECT_GE(s.t_sample_ns, published[k] - 100'000) << k;
    EXPECT_LE(s.t_sample_ns - published[k], least_delay + 100'000) << k;
    EXPECT_LE(s.t_sample_ns, s.t_receive_ns) << k;
  }
  EXPECT_EQ(got[40].status, core::ToolStatus::missing);  // its STATUS: no pose now
  EXPECT_EQ(got[40].tool_name(), "Laparoscope");
}

TEST(IgtlTracker, ABurstLargerThanOneReadIsTakenWholeWithoutMoreBytes) {
  auto server = serve(0);
  IgtlTracker tracker({.port = server->port(), .transforms = {"LaparoscopeToTracker"}}, hal::monotonic_clock());
  emtracker::LinkSupervisor link(tracker, hal::monotonic_clock());
  ASSERT_TRUE(link.connect());
  for (int k = 0; k < 300 && server->clients() == 0; ++k) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  const std::int64_t t = hal::monotonic_clock().now_ns();
  for (int k = 0; k < 40; ++k) server->publish_pose("LaparoscopeToTracker", pose_at(k), t + k * 1000);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // all 40 here before the first read
  auto got = read_samples(link, 40);  // 16 a read at most (kMaxToolsPerFrame), then nothing more comes
  ASSERT_EQ(got.size(), 40u);
  for (int k = 0; k < 40; ++k) EXPECT_LT((got[k].position_mm - pose_at(k).translation_mm).norm(), 1e-4) << k;
}

TEST(IgtlTracker, ReconnectsWhenTheServerComesBack) {
  auto server = serve(0);
  const int port = server->port();
  IgtlTracker tracker({.port = port, .transforms = {"LaparoscopeToTracker"}}, hal::monotonic_clock());
  emtracker::LinkSupervisor link(tracker, hal::monotonic_clock(),
                                 {.initial_backoff_ns = 20'000'000, .max_backoff_ns = 100'000'000});
  ASSERT_TRUE(link.connect());
  server.reset();  // the server goes away
  std::array<core::ToolSample, emtracker::kMaxToolsPerFrame> buf;
  for (int k = 0; k < 200 && link.state() != emtracker::LinkSupervisor::State::reconnecting; ++k) (void)link.poll(buf);
  ASSERT_EQ(link.state(), emtracker::LinkSupervisor::State::reconnecting);
  EXPECT_NE(link.last_error()->message.find("the server closed the connection"), std::string::npos);
  for (int k = 0; k < 20; ++k) (void)link.poll(buf), std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_TRUE(link.last_error());
  EXPECT_NE(link.last_error()->message.find("cannot connect (Connection refused)"), std::string::npos)
      << link.last_error()->message;
  auto back = serve(port);
  ASSERT_TRUE(back);
  for (int k = 0; k < 300 && back->clients() == 0; ++k) {
    (void)link.poll(buf);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(back->clients(), 1);
  EXPECT_EQ(tracker.counters().reconnects, 1u);
  back->publish_pose("LaparoscopeToTracker", pose_at(3), hal::monotonic_clock().now_ns());
  auto got = read_samples(link, 1);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_LT((got[0].position_mm - pose_at(3).translation_mm).norm(), 1e-4);
}

TEST(IgtlTracker, RefusesAServerThatIsNotThere) {
  const int port = serve(0)->port();  // a port nothing listens on: the server's, after it went
  IgtlTracker tracker({.port = port, .transforms = {"A"}}, hal::monotonic_clock());
  auto s = tracker.open();
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().message, "igtl://127.0.0.1:" + std::to_string(port) +
                                   ": cannot connect (Connection refused): is the OpenIGTLink server running?");
}

}  // namespace
}  // namespace lapnav::igtl
