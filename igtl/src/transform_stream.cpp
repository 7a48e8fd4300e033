#include "lapnav/igtl/transform_stream.hpp"

#include <igtlMessageHeader.h>
#include <igtlStatusMessage.h>
#include <igtlTrackingDataMessage.h>
#include <igtlTransformMessage.h>
#include <igtl_header.h>
#include <igtl_tdata.h>
#include <igtl_transform.h>

#include <algorithm>
#include <cstring>

#include "lapnav/hal/clock.hpp"
#include "lapnav/igtl/messages.hpp"

namespace lapnav::igtl {
namespace {

constexpr std::uint64_t kMaxBody = 64u << 20;  // larger is not a tracker's message: passed over unread
constexpr std::string_view kSuffix = "ToTracker";
constexpr std::size_t kStatusFixedSize = 30;  // code, subcode, error name; then the text, NUL-ended
// The clock model's ticks: the message's wall-clock time in microseconds.
constexpr core::ClockAlignmentConfig kStampClock{.nominal_tick_hz = 1e6, .max_delay_ns = 100'000'000};

std::int64_t stamp_ns(std::uint64_t stamp) {  // 32 bits of seconds, 32 of a fraction
  return static_cast<std::int64_t>(stamp >> 32) * hal::kNsPerS +
         static_cast<std::int64_t>(((stamp & 0xffffffffULL) * 1'000'000'000ULL) >> 32);
}

template <class Message>
bool unpack(Message& m, std::span<const std::uint8_t> bytes) {
  auto header = ::igtl::MessageHeader::New();
  header->InitPack();
  std::memcpy(header->GetPackPointer(), bytes.data(), kHeaderSize);
  header->Unpack();
  m->SetMessageHeader(header);
  m->AllocatePack();
  // The body the library made room for, from the header as it read it, must be the one here.
  if (static_cast<std::size_t>(m->GetPackBodySize()) != bytes.size() - kHeaderSize) return false;
  std::memcpy(m->GetPackBodyPointer(), bytes.data() + kHeaderSize, bytes.size() - kHeaderSize);
  return (m->Unpack(1) & ::igtl::MessageHeader::UNPACK_BODY) != 0;
}

Eigen::Matrix4d to_eigen(const ::igtl::Matrix4x4& m) {
  Eigen::Matrix4d out;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) out(r, c) = m[r][c];
  return out;
}

}  // namespace

std::string tool_name(std::string_view transform) {
  if (transform.size() > kSuffix.size() && transform.ends_with(kSuffix)) transform.remove_suffix(kSuffix.size());
  return std::string(transform);
}

TransformStream::TransformStream(std::vector<std::string> transforms)
    : transforms_(std::move(transforms)), alignment_(kStampClock) {
  input_.reserve(1 << 16);
}

void TransformStream::restart() {
  input_.clear();
  skip_ = 0;
  alignment_.reset();
}

void TransformStream::add(std::span<const std::uint8_t> bytes, std::int64_t t_receive_ns) {
  const std::uint64_t passed = std::min<std::uint64_t>(skip_, bytes.size());
  skip_ -= passed;
  bytes = bytes.subspan(passed);
  input_.insert(input_.end(), bytes.begin(), bytes.end());
  received_ns_ = t_receive_ns;
}

bool TransformStream::pending() const { return input_.size() >= kHeaderSize; }

core::Result<std::size_t> TransformStream::take(std::span<core::ToolSample> out, emtracker::LinkCounters& counters) {
  std::size_t n = 0, at = 0;
  while (input_.size() - at >= kHeaderSize && n < out.size()) {
    auto header = read_header(std::span<const std::uint8_t, kHeaderSize>(input_.data() + at, kHeaderSize));
    if (!header) {
      input_.clear();
      counters.malformed++;
      return core::Error{core::ErrorKind::port_io, "the server sent " + header.error().message};
    }
    const std::uint64_t body = header.value().body_size;
    if (body > kMaxBody) {
      counters.resyncs++;
      at += kHeaderSize;
      const std::uint64_t here = std::min<std::uint64_t>(body, input_.size() - at);
      at += here;
      skip_ = body - here;
      continue;
    }
    if (input_.size() - at < kHeaderSize + body) break;
    message(std::span(input_).subspan(at, kHeaderSize + body), out, n, counters);
    at += kHeaderSize + body;
  }
  input_.erase(input_.begin(), input_.begin() + static_cast<std::ptrdiff_t>(at));
  counters.samples += n;
  return n;
}

void TransformStream::message(std::span<const std::uint8_t> bytes, std::span<core::ToolSample> out, std::size_t& n,
                              emtracker::LinkCounters& counters) {
  const Header header = read_header(std::span<const std::uint8_t, kHeaderSize>(bytes.data(), kHeaderSize)).value();
  const std::size_t body = bytes.size() - kHeaderSize;
  const auto wanted = [&](std::string_view name) {
    return std::find(transforms_.begin(), transforms_.end(), name) != transforms_.end();
  };
  // The library unpacks a body of its type's size only: a shorter one would be read past its end.
  const auto sized = [&](bool ok) {
    if (!ok) counters.malformed++;
    return ok;
  };
  if (header.version != IGTL_HEADER_VERSION) {  // protocol version 3's extended headers: not this library's
    counters.malformed++;
    return;
  }
  if (header.type == "TRANSFORM" && wanted(header.device_name)) {
    auto m = ::igtl::TransformMessage::New();
    if (!sized(body == IGTL_TRANSFORM_SIZE)) return;
    if (!unpack(m, bytes)) {
      counters.crc_errors++;
      return;
    }
    counters.replies++;
    ::igtl::Matrix4x4 matrix;
    m->GetMatrix(matrix);
    const Eigen::Matrix4d pose = to_eigen(matrix);
    emit(header.device_name, &pose, header.timestamp, out, n, counters);
  } else if (header.type == "TDATA") {
    auto m = ::igtl::TrackingDataMessage::New();
    if (!sized(body % IGTL_TDATA_ELEMENT_SIZE == 0)) return;
    if (!unpack(m, bytes)) {
      counters.crc_errors++;
      return;
    }
    counters.replies++;
    for (int k = 0; k < m->GetNumberOfTrackingDataElements() && n < out.size(); ++k) {
      ::igtl::TrackingDataElement::Pointer e;
      m->GetTrackingDataElement(k, e);
      if (!wanted(e->GetName())) continue;
      ::igtl::Matrix4x4 matrix;
      e->GetMatrix(matrix);
      const Eigen::Matrix4d pose = to_eigen(matrix);
      emit(e->GetName(), &pose, header.timestamp, out, n, counters);
    }
  } else if (header.type == "STATUS" && wanted(header.device_name)) {
    auto m = ::igtl::StatusMessage::New();
    if (!sized(body > kStatusFixedSize && bytes.back() == 0)) return;
    if (!unpack(m, bytes)) {
      counters.crc_errors++;
      return;
    }
    if (m->GetCode() != ::igtl::StatusMessage::STATUS_OK)
      emit(header.device_name, nullptr, header.timestamp, out, n, counters);
  }
}

void TransformStream::emit(std::string_view transform, const Eigen::Matrix4d* matrix, std::uint64_t stamp,
                           std::span<core::ToolSample> out, std::size_t& n, emtracker::LinkCounters& counters) {
  if (n >= out.size()) return;
  core::ToolSample& s = out[n++];
  s = core::ToolSample{};
  s.set_tool_name(tool_name(transform));
  s.t_receive_ns = received_ns_;
  s.device_frame = frame_++;
  // A server that does not stamp its messages (time 0): the sample is dated by its arrival.
  s.t_sample_ns = received_ns_;
  if (stamp != 0) {
    const core::ClockMapping mapped = alignment_.add(stamp_ns(stamp) / 1000, received_ns_);
    s.t_sample_ns = mapped.t_sample_ns;
    s.clock_suspect = mapped.suspect;
    counters.clock_suspect += mapped.suspect;
  }
  s.status = core::ToolStatus::missing;
  if (!matrix) return;
  auto pose =
      matrix->allFinite() ? core::pose_from_matrix(*matrix) : core::Result<core::Pose>(core::invalid("not finite"));
  if (!pose) {  // not a rigid motion, or not finite: no pose, counted
    counters.malformed++;
    return;
  }
  s.status = core::ToolStatus::ok;
  s.has_position = s.has_orientation = true;
  s.position_mm = pose.value().translation_mm;
  s.orientation = pose.value().rotation;
}

}  // namespace lapnav::igtl
