#include "lapnav/igtl/messages.hpp"

#include <igtlImageMessage.h>
#include <igtlPolyDataMessage.h>
#include <igtlStatusMessage.h>
#include <igtlStringMessage.h>
#include <igtlTrackingDataMessage.h>
#include <igtlTransformMessage.h>
#include <igtl_capability.h>
#include <igtl_header.h>
#include <igtl_tdata.h>
#include <igtl_util.h>

#include <arpa/inet.h>

#include <algorithm>
#include <array>
#include <cstring>

namespace lapnav::igtl {
namespace {

template <class Message>
void stamp(Message& m, std::string_view name, std::int64_t wall_ns) {
  const std::string n(name.substr(0, IGTL_HEADER_NAME_SIZE));
  m->SetDeviceName(n.c_str());
  ::igtl::TimeStamp::Pointer ts = ::igtl::TimeStamp::New();
  ts->SetTime(static_cast<igtlUint32>(wall_ns / 1'000'000'000), static_cast<igtlUint32>(wall_ns % 1'000'000'000));
  m->SetTimeStamp(ts);
}

template <class Message>
Packed packed(Message& m) {
  m->Pack();
  const auto* p = static_cast<const std::uint8_t*>(m->GetPackPointer());
  return Packed(p, p + m->GetPackSize());
}

void to_matrix(const core::Pose& pose, ::igtl::Matrix4x4 out) {
  const Eigen::Matrix4d m = pose.matrix();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) out[r][c] = static_cast<float>(m(r, c));
}

// Protocol version 2's message types (its specification's index of messages).
constexpr std::array<std::string_view, 18> kTypes{
    "TRANSFORM", "POSITION", "IMAGE",  "STATUS", "CAPABILITY", "STRING",   "TDATA",  "QTDATA", "POINT",
    "TRAJ",      "IMGMETA",  "LBMETA", "COLORT", "NDARRAY",    "POLYDATA", "SENSOR", "BIND",   "QTRANS"};
constexpr std::size_t kErrorNameLength = 19;  // STATUS's 20 bytes, NUL-terminated

// The short names GET_ and the rest use where the type and the prefix would pass the header's
// 12 letters (GET_TRANS, GET_CAPABIL).
constexpr std::array<std::string_view, 2> kShortTypes{"TRANS", "CAPABIL"};

}  // namespace

Packed pack_transform(std::string_view name, const core::Pose& pose, std::int64_t wall_ns) {
  auto m = ::igtl::TransformMessage::New();
  stamp(m, name, wall_ns);
  ::igtl::Matrix4x4 matrix;
  to_matrix(pose, matrix);
  m->SetMatrix(matrix);
  return packed(m);
}

Packed pack_status(std::string_view name, StatusCode code, std::string_view error_name, std::string_view text,
                   std::int64_t wall_ns) {
  auto m = ::igtl::StatusMessage::New();
  stamp(m, name, wall_ns);
  m->SetCode(static_cast<int>(code));
  m->SetSubCode(0);
  const std::string error(error_name.substr(0, kErrorNameLength));
  m->SetErrorName(error.c_str());
  const std::string status(text);
  m->SetStatusString(status.c_str());
  return packed(m);
}

Packed pack_string(std::string_view name, std::string_view text, std::int64_t wall_ns) {
  auto m = ::igtl::StringMessage::New();
  stamp(m, name, wall_ns);
  const std::string s(text);
  m->SetString(s.c_str());
  return packed(m);
}

Packed pack_tdata(std::span<const NamedPose> poses, std::int64_t wall_ns) {
  auto m = ::igtl::TrackingDataMessage::New();
  stamp(m, "Tracker", wall_ns);
  for (const NamedPose& p : poses) {
    auto e = ::igtl::TrackingDataElement::New();
    const std::string n(std::string_view(p.name).substr(0, IGTL_TDATA_LEN_NAME));
    e->SetName(n.c_str());
    e->SetType(::igtl::TrackingDataElement::TYPE_6D);
    ::igtl::Matrix4x4 matrix;
    to_matrix(p.pose, matrix);
    e->SetMatrix(matrix);
    m->AddTrackingDataElement(e);
  }
  return packed(m);
}

Packed pack_rts_tdata(bool started, std::int64_t wall_ns) {
  auto m = ::igtl::RTSTrackingDataMessage::New();
  stamp(m, "Tracker", wall_ns);
  m->SetStatus(started ? ::igtl::RTSTrackingDataMessage::STATUS_SUCCESS : ::igtl::RTSTrackingDataMessage::STATUS_ERROR);
  return packed(m);
}

// A fixed-size text field of the protocol: the text, NUL-padded.
void put(char* field, std::size_t size, std::string_view text) {
  std::memset(field, 0, size);
  std::memcpy(field, text.data(), std::min(text.size(), size));
}

// By the library's C layer: its CapabilityMessage class never frees the type list it
// allocates for each pack.
Packed pack_capability(std::span<const char* const> types, std::int64_t wall_ns) {
  igtl_capability_info info;
  igtl_capability_init_info(&info);
  igtl_capability_alloc_info(&info, static_cast<int>(types.size()));
  for (std::size_t k = 0; k < types.size(); ++k)
    put(reinterpret_cast<char*>(info.typenames[k]), IGTL_HEADER_TYPE_SIZE, types[k]);
  Packed out(kHeaderSize + igtl_capability_get_length(&info));
  igtl_capability_pack(&info, out.data() + kHeaderSize);
  igtl_capability_free_info(&info);
  igtl_header h{};
  h.version = IGTL_HEADER_VERSION;
  put(h.name, sizeof h.name, "CAPABILITY");
  put(h.device_name, sizeof h.device_name, "Tracker");
  h.timestamp = (static_cast<std::uint64_t>(wall_ns / 1'000'000'000) << 32) |
                ((static_cast<std::uint64_t>(wall_ns % 1'000'000'000) << 32) / 1'000'000'000);
  h.body_size = out.size() - kHeaderSize;
  h.crc = crc64(out.data() + kHeaderSize, h.body_size, 0ULL);
  igtl_header_convert_byte_order(&h);
  std::memcpy(out.data(), &h, kHeaderSize);
  return out;
}

Packed pack_image(std::string_view name, std::uint32_t width, std::uint32_t height, int channels,
                  std::span<const std::uint8_t> pixels, const ImagePlane& plane, std::int64_t wall_ns) {
  auto m = ::igtl::ImageMessage::New();
  stamp(m, name, wall_ns);
  m->SetDimensions(static_cast<int>(width), static_cast<int>(height), 1);
  const double sx = plane.depth_mm / plane.fx, sy = plane.depth_mm / plane.fy;
  m->SetSpacing(static_cast<float>(sx), static_cast<float>(sy), 1.0F);
  m->SetScalarTypeToUint8();
  m->SetNumComponents(channels);
  m->SetEndian(::igtl::ImageMessage::ENDIAN_LITTLE);
  // The matrix's columns are the image's i, j and k directions; its translation the centre of
  // the image (the protocol's IMAGE geometry).
  ::igtl::Matrix4x4 matrix;
  ::igtl::IdentityMatrix(matrix);
  matrix[0][3] = static_cast<float>(((width - 1) / 2.0 - plane.cx) * sx);
  matrix[1][3] = static_cast<float>(((height - 1) / 2.0 - plane.cy) * sy);
  matrix[2][3] = static_cast<float>(plane.depth_mm);
  m->SetMatrix(matrix);
  m->AllocateScalars();
  const std::size_t n = std::min<std::size_t>(pixels.size(), static_cast<std::size_t>(m->GetImageSize()));
  std::memcpy(m->GetScalarPointer(), pixels.data(), n);
  return packed(m);
}

Packed pack_polydata(std::string_view name, std::span<const Eigen::Vector3f> points,
                     std::span<const std::uint32_t> triangles, std::int64_t wall_ns) {
  auto m = ::igtl::PolyDataMessage::New();
  stamp(m, name, wall_ns);
  auto point_array = ::igtl::PolyDataPointArray::New();
  for (const Eigen::Vector3f& p : points) point_array->AddPoint(p.x(), p.y(), p.z());
  m->SetPoints(point_array);
  auto polygons = ::igtl::PolyDataCellArray::New();
  for (std::size_t k = 0; k + 2 < triangles.size(); k += 3) {
    igtlUint32 cell[3] = {triangles[k], triangles[k + 1], triangles[k + 2]};
    polygons->AddCell(3, cell);
  }
  m->SetPolygons(polygons);
  return packed(m);
}

bool is_known_type(std::string_view type) {
  for (std::string_view prefix : {"GET_", "STT_", "STP_", "RTS_"})
    if (type.starts_with(prefix)) {
      type.remove_prefix(prefix.size());
      if (std::find(kShortTypes.begin(), kShortTypes.end(), type) != kShortTypes.end()) return true;
      break;
    }
  return std::find(kTypes.begin(), kTypes.end(), type) != kTypes.end();
}

core::Result<Header> read_header(std::span<const std::uint8_t, kHeaderSize> bytes) {
  igtl_header h;
  static_assert(sizeof h == kHeaderSize);
  std::memcpy(&h, bytes.data(), sizeof h);
  igtl_header_convert_byte_order(&h);
  const auto text = [](const char* field, std::size_t size) {
    return std::string(field, std::find(field, field + size, '\0'));
  };
  Header out{h.version,
             text(h.name, IGTL_HEADER_TYPE_SIZE),
             text(h.device_name, IGTL_HEADER_NAME_SIZE),
             h.timestamp,
             h.body_size,
             h.crc};
  if (out.version != 1 && out.version != 2)
    return core::invalid("a header of protocol version " + std::to_string(out.version) +
                         ", where the unit speaks versions 1 and 2");
  if (!std::all_of(out.type.begin(), out.type.end(), [](char c) { return c > ' ' && c < 127; }) || out.type.empty())
    return core::invalid("a message type that is not printable text");
  return out;
}

std::uint64_t max_request_body(std::string_view type) {
  if (type == "STT_TDATA") return IGTL_STT_TDATA_SIZE;
  if (type == "GET_TRANS" || type == "GET_STATUS" || type == "GET_CAPABIL" || type == "GET_POLYDATA" ||
      type == "STP_TDATA")
    return 0;
  return UINT64_MAX;
}

core::Result<Request> read_request(const Header& header, std::span<const std::uint8_t> body) {
  if (body.size() != header.body_size || header.body_size > max_request_body(header.type))
    return core::invalid("a " + header.type + " with a body of " + std::to_string(header.body_size) +
                         " bytes, where it has at most " + std::to_string(max_request_body(header.type)));
  const igtl_uint64 crc = crc64(const_cast<std::uint8_t*>(body.data()), body.size(), 0ULL);
  if (crc != header.crc) return core::invalid("a " + header.type + " whose CRC-64 does not match its body");
  Request r;
  r.device_name = header.device_name;
  if (header.type == "GET_TRANS") r.kind = Request::Kind::get_transform;
  if (header.type == "GET_STATUS") r.kind = Request::Kind::get_status;
  if (header.type == "GET_CAPABIL") r.kind = Request::Kind::get_capability;
  if (header.type == "GET_POLYDATA") r.kind = Request::Kind::get_polydata;
  if (header.type == "STP_TDATA") r.kind = Request::Kind::stop_tdata;
  if (header.type == "STT_TDATA") {
    r.kind = Request::Kind::start_tdata;
    std::int32_t resolution = 0;
    if (body.size() >= sizeof resolution) {
      std::memcpy(&resolution, body.data(), sizeof resolution);
      resolution = static_cast<std::int32_t>(ntohl(static_cast<std::uint32_t>(resolution)));  // big-endian
    }
    if (resolution < 0)
      return core::invalid("an STT_TDATA asking for a resolution of " + std::to_string(resolution) + " ms");
    r.resolution_ms = resolution;
  }
  return r;
}

}  // namespace lapnav::igtl
