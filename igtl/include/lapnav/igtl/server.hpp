#pragma once
// The unit's OpenIGTLink server (docs/openigtlink.md): 3D Slicer, PLUS and their
// peers connect on TCP and receive the tools' poses, the unit's state and the video.
//   the unit's threads  publish_* and offer_frame: into a queue or buffer of their own, with no
//                       allocation and no wait, and a tick on an eventfd to wake the server;
//   server thread       accepts, reads what clients ask, packs each message once
//                       (libopenigtlink) and puts it in each client's queue;
//   image thread        converts and packs the frames an IMAGE is due for;
//   a sender per client sends its own queue. A client that falls behind loses its oldest
//                       messages (counted); one that takes nothing for the stall timeout is
//                       disconnected. Neither delays the unit or another client.
// A client whose input is not OpenIGTLink (a wrong CRC, a body size that lies, an unknown type,
// a flood) is logged once and dropped.
#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "lapnav/camera/frame.hpp"
#include "lapnav/core/camera/camera_model.hpp"
#include "lapnav/core/geometry/pose.hpp"
#include "lapnav/core/result.hpp"
#include "lapnav/hal/clock.hpp"
#include "lapnav/igtl/messages.hpp"

namespace lapnav::igtl {

struct ServerConfig {
  std::string bind = "127.0.0.1";  // an IPv4 address; 0.0.0.0 (every interface) only with allow_remote
  int port = 18944;                // 0: a free port, which port() gives
  bool allow_remote = false;
  int max_clients = 4;
  std::size_t queue_messages = 512;     // each client's
  std::size_t queue_bytes = 64u << 20;  // each client's
  std::int64_t stall_timeout_ns = 2 * hal::kNsPerS;
  double image_hz = 0;     // IMAGE messages a second, at most one per frame; 0: none
  int image_channels = 3;  // 3: RGB, 1: grey
};

// The bind rule: refusals name the field and the value.
core::Status check_config(const ServerConfig& config);

struct ServerCounters {
  std::uint64_t accepted = 0;
  std::uint64_t refused = 0;     // over max_clients
  std::uint64_t dropped = 0;     // for what they sent
  std::uint64_t stalled = 0;     // took nothing for the stall timeout
  std::uint64_t sent = 0;        // messages, over all clients
  std::uint64_t lost = 0;        // messages a client's full queue lost
  std::uint64_t notes_lost = 0;  // the unit's news lost to a full queue (the server thread behind)
  std::uint64_t images = 0;      // IMAGE messages packed (one not sent before the next is replaced)
};

// What the camera thread's frames become: their mode, where the lens puts their pixels, and,
// given the lens's distortion, the IMAGE undistorted to its pinhole (thesis sec. 4.3.2), so that
// the plane's geometry holds at every pixel.
struct VideoForImages {
  std::uint32_t fourcc = 0, width = 0, height = 0;
  std::size_t max_bytes = 0;
  ImagePlane plane;
  std::optional<core::CameraModel> undistort;
};

class Server {
 public:
  // Listens, and starts the server thread.
  static core::Result<std::unique_ptr<Server>> start(const ServerConfig& config, const hal::Clock& clock);
  ~Server();  // disconnects every client and joins every thread
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  int port() const;

  // The tracker thread: a tool's pose measured at t_ns (the unit's clock), sent as TRANSFORM
  // `name`; or that it has none and why, sent as STATUS `name` when it changes (a tool without
  // a pose gets no TRANSFORM: a peer must not draw it as if it were good).
  void publish_pose(std::string_view name, const core::Pose& pose, std::int64_t t_ns);
  void publish_invalid(std::string_view name, StatusCode code, std::string_view why, std::int64_t t_ns);
  // The render thread: a STRING `name` (the overlay's state), sent when it changes.
  void publish_text(std::string_view name, std::string_view text, std::int64_t t_ns);
  // A mesh a client may ask for by name (GET_POLYDATA), in the CT's frame (CTToTracker's).
  void offer_mesh(std::string_view name, std::span<const Eigen::Vector3f> points,
                  std::span<const std::uint32_t> triangles);
  // Before the camera thread's first offer_frame.
  void expect_video(const VideoForImages& video);
  // The camera thread: a frame, copied when an image is due and the last one was taken.
  void offer_frame(const camera::Frame& frame);

  ServerCounters counters() const;
  int clients() const;

  struct State;

 private:
  explicit Server(std::unique_ptr<State> state);
  std::unique_ptr<State> s_;
};

}  // namespace lapnav::igtl
