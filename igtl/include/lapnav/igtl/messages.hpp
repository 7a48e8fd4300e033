#pragma once
// The OpenIGTLink messages the unit sends and takes (docs/openigtlink.md), packed and
// read by the protocol's reference implementation (libopenigtlink, protocol version 2). Every
// message carries a wall-clock time (wall_clock.hpp); poses are in millimetres.
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "lapnav/core/geometry/pose.hpp"
#include "lapnav/core/result.hpp"

namespace lapnav::igtl {

using Packed = std::vector<std::uint8_t>;
using SharedPacked = std::shared_ptr<const Packed>;  // one message sent to several clients

inline constexpr std::size_t kHeaderSize = 58;  // the protocol's fixed header

// The STATUS codes the unit sends (the protocol's table of status codes).
enum class StatusCode : std::uint16_t { ok = 1, not_found = 4, not_ready = 13 };

Packed pack_transform(std::string_view name, const core::Pose& pose, std::int64_t wall_ns);
Packed pack_status(std::string_view name, StatusCode code, std::string_view error_name, std::string_view text,
                   std::int64_t wall_ns);
Packed pack_string(std::string_view name, std::string_view text, std::int64_t wall_ns);

struct NamedPose {
  std::string name;
  core::Pose pose;
};
// TDATA: every pose as one element (type 6DOF); its device name is the unit's, "Tracker".
Packed pack_tdata(std::span<const NamedPose> poses, std::int64_t wall_ns);
Packed pack_rts_tdata(bool started, std::int64_t wall_ns);  // the answer to STT_TDATA and STP_TDATA
Packed pack_capability(std::span<const char* const> types, std::int64_t wall_ns);

// Where an image's pixels lie: pixel (i, j) on the plane z = depth_mm of the camera's frame
// (x right, y down), at the point the lens projects to (i, j), so that a peer that puts the
// image under CameraToTracker shows it where the camera sees.
struct ImagePlane {
  double fx = 1, fy = 1, cx = 0, cy = 0;  // pixels
  double depth_mm = 100;
};
// IMAGE of an RGB24 (channels 3) or grey (channels 1) frame, rows top first.
Packed pack_image(std::string_view name, std::uint32_t width, std::uint32_t height, int channels,
                  std::span<const std::uint8_t> pixels, const ImagePlane& plane, std::int64_t wall_ns);

// POLYDATA of a triangle mesh: its points (mm, in the mesh's frame) and triangles as polygons.
Packed pack_polydata(std::string_view name, std::span<const Eigen::Vector3f> points,
                     std::span<const std::uint32_t> triangles, std::int64_t wall_ns);

// A message's header, as received: refused when it is not one (its version, a type that is not text).
struct Header {
  std::uint16_t version = 0;
  std::string type, device_name;
  std::uint64_t timestamp = 0, body_size = 0, crc = 0;
};
core::Result<Header> read_header(std::span<const std::uint8_t, kHeaderSize> bytes);
// Whether `type` is one of protocol version 2's message types, or a GET_, STT_, STP_ or RTS_ of one.
bool is_known_type(std::string_view type);

// What a client asks of the unit.
struct Request {
  enum class Kind {
    get_transform,
    get_status,
    get_capability,
    get_polydata,
    start_tdata,
    stop_tdata,
    other
  } kind = Kind::other;
  std::string device_name;
  int resolution_ms = 0;  // start_tdata: the interval the client asks for; 0: the unit's own rate
};
// The body's size is checked for the type, and its CRC-64 against the header's.
core::Result<Request> read_request(const Header& header, std::span<const std::uint8_t> body);
// The largest body the unit reads of each type it takes (others are skipped unread).
std::uint64_t max_request_body(std::string_view type);

}  // namespace lapnav::igtl
