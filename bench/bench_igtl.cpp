// The OpenIGTLink server (igtl/server.hpp) on loopback, against a baseline in the same run: the
// reference library used as its examples use it, each message packed and sent to every client
// by the thread that has it (igtl::ServerSocket, igtl::Socket::Send). Both serve the same
// clients, which read with the library's classes.
//   poses:  4 tools' TRANSFORMs at 40 Hz and at 1 kHz to 3 clients: from the pose handed over
//           (publish_pose, or the baseline's pack) to each client's receipt, p50 and p99; the
//           publishing thread's CPU time per pose; the process's CPU.
//   images: a YUYV camera's frames at 768x576 25 fps and 1920x1080 60 fps to 1 and 3 clients:
//           images received per second by each client, capture to receipt p50 and p99, the
//           camera thread's CPU time per frame, the process's CPU.
// Goal: 1 kHz of transforms to 3 clients with p99 under 1 ms, and video at the card's rate.
// Writes build/reports/igtl_poses.csv and igtl_images.csv.
#include <igtlClientSocket.h>
#include <igtlImageMessage.h>
#include <igtlMessageHeader.h>
#include <igtlServerSocket.h>
#include <igtlTransformMessage.h>
#include <linux/videodev2.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <time.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <thread>
#include <tuple>
#include <vector>

#include "lapnav/camera/convert.hpp"
#include "lapnav/igtl/server.hpp"

namespace camera = lapnav::camera;
namespace core = lapnav::core;
namespace hal = lapnav::hal;

namespace {

std::int64_t now_ns(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return ts.tv_sec * hal::kNsPerS + ts.tv_nsec;
}

struct Percentiles {
  double p50 = 0, p99 = 0;
};
Percentiles percentiles(std::vector<double> v) {
  if (v.empty()) return {};
  std::sort(v.begin(), v.end());
  return {v[v.size() / 2], v[std::min(v.size() - 1, v.size() * 99 / 100)]};
}

// A client: reads every message with the library's classes; for each, the wall clock at receipt
// less the message's time.
class Client {
 public:
  explicit Client(int port) {
    socket_ = igtl::ClientSocket::New();
    if (socket_->ConnectToServer("127.0.0.1", port) != 0) throw std::runtime_error("no server");
    thread_ = std::thread([this] { run(); });
  }
  ~Client() {
    socket_->CloseSocket();
    if (thread_.joinable()) thread_.join();
  }
  std::vector<double> latencies_ms() {
    std::lock_guard lock(mutex_);
    return latencies_;
  }
  std::size_t received(const char* type) {
    std::lock_guard lock(mutex_);
    return type[0] == 'I' ? images_ : transforms_;
  }

 private:
  void run() {
    auto header = igtl::MessageHeader::New();
    std::vector<std::uint8_t> body;
    while (true) {
      header->InitPack();
      if (socket_->Receive(header->GetPackPointer(), header->GetPackSize()) != header->GetPackSize()) return;
      header->Unpack();
      body.resize(static_cast<std::size_t>(header->GetBodySizeToRead()));
      if (!body.empty() &&
          socket_->Receive(body.data(), static_cast<int>(body.size())) != static_cast<int>(body.size()))
        return;
      const std::int64_t t = now_ns(CLOCK_REALTIME);
      igtl::TimeStamp::Pointer ts = igtl::TimeStamp::New();
      header->GetTimeStamp(ts);
      unsigned sec = 0, nsec = 0;
      ts->GetTimeStamp(&sec, &nsec);
      const bool image = std::string(header->GetDeviceType()) == "IMAGE";
      if (!image && std::string(header->GetDeviceType()) != "TRANSFORM") continue;
      igtl::MessageBase::Pointer m;
      if (image)
        m = igtl::ImageMessage::New();
      else
        m = igtl::TransformMessage::New();
      m->SetMessageHeader(header);
      m->AllocatePack();
      std::copy(body.begin(), body.end(), static_cast<std::uint8_t*>(m->GetPackBodyPointer()));
      if (!(m->Unpack(1) & igtl::MessageHeader::UNPACK_BODY)) continue;
      std::lock_guard lock(mutex_);
      latencies_.push_back(static_cast<double>(t - (static_cast<std::int64_t>(sec) * hal::kNsPerS + nsec)) / 1e6);
      ++(image ? images_ : transforms_);
    }
  }
  igtl::ClientSocket::Pointer socket_;
  std::thread thread_;
  std::mutex mutex_;
  std::vector<double> latencies_;
  std::size_t images_ = 0, transforms_ = 0;
};

// The baseline: the library's server socket, every message packed and sent to each client in turn
// by the thread that has it.
class LibraryServer {
 public:
  explicit LibraryServer(int clients) : clients_(clients) {
    server_ = igtl::ServerSocket::New();
    for (port_ = 18990; server_->CreateServer(port_) != 0; ++port_) {
    }
  }
  int port() const { return port_; }
  void accept() {
    while (static_cast<int>(sockets_.size()) < clients_)
      if (igtl::Socket::Pointer s = server_->WaitForConnection(1000).GetPointer(); s.IsNotNull()) sockets_.push_back(s);
  }
  template <class Message>
  void send(Message& m) {
    m->Pack();
    for (auto& s : sockets_) s->Send(m->GetPackPointer(), m->GetPackSize());
  }
  ~LibraryServer() {
    for (auto& s : sockets_) s->CloseSocket();
    server_->CloseSocket();
  }

 private:
  int clients_, port_ = 0;
  igtl::ServerSocket::Pointer server_;
  std::vector<igtl::Socket::Pointer> sockets_;
};

core::Pose pose(int k, int tool) {
  core::Pose p;
  p.translation_mm = {k * 0.01, tool * 10.0, -250};
  return p;
}

struct Row {
  std::string what, server;
  int clients = 0;
  double rate_hz = 0, received_hz = 0;
  Percentiles latency_ms;
  double publish_us = 0, cpu_percent = 0;
};

template <class Publish>
Row poses(const char* server_name, double rate_hz, double seconds, std::vector<std::unique_ptr<Client>>& clients,
          Publish publish) {
  const int ticks = static_cast<int>(rate_hz * seconds);
  const std::int64_t period = static_cast<std::int64_t>(1e9 / rate_hz);
  const std::int64_t cpu0 = now_ns(CLOCK_PROCESS_CPUTIME_ID), t0 = now_ns(CLOCK_MONOTONIC);
  std::int64_t publishing = 0;
  for (int k = 0; k < ticks; ++k) {
    const std::int64_t before = now_ns(CLOCK_THREAD_CPUTIME_ID);
    for (int tool = 0; tool < 4; ++tool) publish(k, tool);
    publishing += now_ns(CLOCK_THREAD_CPUTIME_ID) - before;
    hal::monotonic_clock().sleep_until_ns(t0 + (k + 1) * period);
  }
  const double offered_s = static_cast<double>(now_ns(CLOCK_MONOTONIC) - t0) / 1e9;  // longer when it fell behind
  std::this_thread::sleep_for(std::chrono::milliseconds(200));                       // the last ones arrive
  const double elapsed = static_cast<double>(now_ns(CLOCK_MONOTONIC) - t0) / 1e9;
  Row r{"poses", server_name, static_cast<int>(clients.size()), rate_hz};
  std::vector<double> all;
  std::size_t received = 0;
  for (auto& c : clients) {
    auto l = c->latencies_ms();
    all.insert(all.end(), l.begin(), l.end());
    received += c->received("TRANSFORM");
  }
  r.received_hz = static_cast<double>(received) / static_cast<double>(clients.size()) / 4 / offered_s;
  r.latency_ms = percentiles(all);
  r.publish_us = static_cast<double>(publishing) / ticks / 4 / 1e3;
  r.cpu_percent = static_cast<double>(now_ns(CLOCK_PROCESS_CPUTIME_ID) - cpu0) / 1e9 / elapsed * 100;
  return r;
}

std::vector<std::unique_ptr<Client>> connect(int port, int n) {
  std::vector<std::unique_ptr<Client>> clients;
  for (int k = 0; k < n; ++k) clients.push_back(std::make_unique<Client>(port));
  return clients;
}

Row ours_poses(double rate_hz, double seconds) {
  auto started = lapnav::igtl::Server::start({.port = 0}, hal::monotonic_clock());
  auto server = std::move(started.value());
  auto clients = connect(server->port(), 3);
  while (server->clients() < 3) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  static const char* names[] = {"LaparoscopeToTracker", "InstrumentToTracker", "CameraToTracker", "CTToTracker"};
  return poses("lapnav", rate_hz, seconds, clients, [&](int k, int tool) {
    server->publish_pose(names[tool], pose(k, tool), hal::monotonic_clock().now_ns());
  });
}

Row library_poses(double rate_hz, double seconds) {
  LibraryServer server(3);
  std::vector<std::unique_ptr<Client>> clients;
  std::thread accepting([&] { server.accept(); });
  clients = connect(server.port(), 3);
  accepting.join();
  static const char* names[] = {"LaparoscopeToTracker", "InstrumentToTracker", "CameraToTracker", "CTToTracker"};
  auto m = igtl::TransformMessage::New();
  igtl::TimeStamp::Pointer ts = igtl::TimeStamp::New();
  return poses("libopenigtlink (sent by the publisher)", rate_hz, seconds, clients, [&](int k, int tool) {
    m->SetDeviceName(names[tool]);
    const std::int64_t wall = now_ns(CLOCK_REALTIME);
    ts->SetTime(static_cast<igtlUint32>(wall / hal::kNsPerS), static_cast<igtlUint32>(wall % hal::kNsPerS));
    m->SetTimeStamp(ts);
    igtl::Matrix4x4 matrix;
    const Eigen::Matrix4d p = pose(k, tool).matrix();
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) matrix[i][j] = static_cast<float>(p(i, j));
    m->SetMatrix(matrix);
    server.send(m);
  });
}

// Frames of a YUYV camera at its rate, offered as the camera thread offers them.
template <class Offer>
Row images(const char* server_name, std::uint32_t w, std::uint32_t h, double fps, double seconds,
           std::vector<std::unique_ptr<Client>>& clients, Offer offer) {
  std::vector<std::uint8_t> yuyv(static_cast<std::size_t>(w) * h * 2);
  for (std::size_t k = 0; k < yuyv.size(); ++k) yuyv[k] = static_cast<std::uint8_t>(k * 13);
  camera::Frame f;
  f.fourcc = V4L2_PIX_FMT_YUYV, f.width = w, f.height = h, f.bytesperline = w * 2, f.data = yuyv;
  const int frames = static_cast<int>(fps * seconds);
  const std::int64_t period = static_cast<std::int64_t>(1e9 / fps);
  const std::int64_t cpu0 = now_ns(CLOCK_PROCESS_CPUTIME_ID), t0 = now_ns(CLOCK_MONOTONIC);
  std::int64_t offering = 0;
  for (int k = 0; k < frames; ++k) {
    f.sequence = static_cast<std::uint32_t>(k);
    f.t_capture_ns = now_ns(CLOCK_MONOTONIC);
    const std::int64_t before = now_ns(CLOCK_THREAD_CPUTIME_ID);
    offer(f);
    offering += now_ns(CLOCK_THREAD_CPUTIME_ID) - before;
    hal::monotonic_clock().sleep_until_ns(t0 + (k + 1) * period);
  }
  const double offered_s = static_cast<double>(now_ns(CLOCK_MONOTONIC) - t0) / 1e9;  // longer when it fell behind
  std::this_thread::sleep_for(std::chrono::milliseconds(300));                       // the last ones arrive
  const double elapsed = static_cast<double>(now_ns(CLOCK_MONOTONIC) - t0) / 1e9;
  char what[32];
  std::snprintf(what, sizeof what, "images %ux%u", w, h);
  Row r{what, server_name, static_cast<int>(clients.size()), fps};
  std::vector<double> all;
  std::size_t received = 0;
  for (auto& c : clients) {
    auto l = c->latencies_ms();
    all.insert(all.end(), l.begin(), l.end());
    received += c->received("IMAGE");
  }
  r.received_hz = static_cast<double>(received) / static_cast<double>(clients.size()) / offered_s;
  r.latency_ms = percentiles(all);
  r.publish_us = static_cast<double>(offering) / frames / 1e3;
  r.cpu_percent = static_cast<double>(now_ns(CLOCK_PROCESS_CPUTIME_ID) - cpu0) / 1e9 / elapsed * 100;
  return r;
}

Row ours_images(std::uint32_t w, std::uint32_t h, double fps, int n, double seconds) {
  auto started = lapnav::igtl::Server::start({.port = 0, .image_hz = fps}, hal::monotonic_clock());
  auto server = std::move(started.value());
  server->expect_video({V4L2_PIX_FMT_YUYV, w, h, static_cast<std::size_t>(w) * h * 2, {}});
  auto clients = connect(server->port(), n);
  while (server->clients() < n) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  return images("lapnav", w, h, fps, seconds, clients, [&](const camera::Frame& f) { server->offer_frame(f); });
}

Row library_images(std::uint32_t w, std::uint32_t h, double fps, int n, double seconds) {
  LibraryServer server(n);
  std::thread accepting([&] { server.accept(); });
  auto clients = connect(server.port(), n);
  accepting.join();
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(w) * h * 3);
  return images(
      "libopenigtlink (sent by the camera's thread)", w, h, fps, seconds, clients, [&](const camera::Frame& f) {
        (void)camera::convert_to_rgb(f, rgb);
        auto m = igtl::ImageMessage::New();
        m->SetDeviceName("Video");
        const std::int64_t wall = now_ns(CLOCK_REALTIME);
        igtl::TimeStamp::Pointer ts = igtl::TimeStamp::New();
        ts->SetTime(static_cast<igtlUint32>(wall / hal::kNsPerS), static_cast<igtlUint32>(wall % hal::kNsPerS));
        m->SetTimeStamp(ts);
        m->SetDimensions(static_cast<int>(w), static_cast<int>(h), 1);
        m->SetScalarTypeToUint8();
        m->SetNumComponents(3);
        m->AllocateScalars();
        std::memcpy(m->GetScalarPointer(), rgb.data(), rgb.size());
        server.send(m);
      });
}

void write(const std::vector<Row>& rows, const char* path, bool images) {
  FILE* f = std::fopen(path, "w");
  std::fprintf(f,
               "%s,server,clients,offered_hz,received_hz_per_client,latency_p50_ms,latency_p99_ms,%s,cpu_percent,"
               "p99_ratio_to_baseline\n",
               images ? "images" : "poses", images ? "camera_thread_us_per_frame" : "publisher_us_per_pose");
  for (const Row& r : rows) {
    const Row* base = nullptr;
    for (const Row& b : rows)
      if (b.what == r.what && b.clients == r.clients && b.rate_hz == r.rate_hz && b.server != "lapnav") base = &b;
    std::fprintf(f, "%s,%s,%d,%.0f,%.1f,%.3f,%.3f,%.1f,%.0f,%.2f\n", r.what.c_str(), r.server.c_str(), r.clients,
                 r.rate_hz, r.received_hz, r.latency_ms.p50, r.latency_ms.p99, r.publish_us, r.cpu_percent,
                 base && base->latency_ms.p99 > 0 ? r.latency_ms.p99 / base->latency_ms.p99 : 1.0);
  }
  std::fclose(f);
  std::printf("wrote %s\n", path);
}

}  // namespace

int main() {
  spdlog::set_level(spdlog::level::warn);
  std::vector<Row> pose_rows, image_rows;
  for (const double hz : {40.0, 1000.0}) {
    const double seconds = hz < 100 ? 5 : 3;
    pose_rows.push_back(ours_poses(hz, seconds));
    pose_rows.push_back(library_poses(hz, seconds));
  }
  for (const auto& [w, h, fps] : {std::tuple{768u, 576u, 25.0}, std::tuple{1920u, 1080u, 60.0}})
    for (const int n : {1, 3}) {
      image_rows.push_back(ours_images(w, h, fps, n, 3));
      image_rows.push_back(library_images(w, h, fps, n, 3));
    }
  std::filesystem::create_directories("build/reports");
  write(pose_rows, "build/reports/igtl_poses.csv", false);
  write(image_rows, "build/reports/igtl_images.csv", true);
  return 0;
}
