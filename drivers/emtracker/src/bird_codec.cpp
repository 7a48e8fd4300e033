#include "lapnav/emtracker/bird_codec.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/LU>

#include "lapnav/core/geometry/rotation.hpp"

namespace lapnav::emtracker::bird {
namespace {

constexpr double kWordScale = 1.0 / 32768.0;
constexpr double kMaxMatrixDeviation = 0.08;

std::int16_t to_word(double value, double full_scale) {
  // The bird's 14-bit value: round to a multiple of 4, clamp to the representable range.
  const double w = std::round(value / full_scale * 32768.0 / 4.0) * 4.0;
  return static_cast<std::int16_t>(std::clamp(w, -32768.0, 32764.0));
}

}  // namespace

std::optional<RecordFormat> format_from_byte(std::uint8_t c) {
  switch (c) {
    case 'V':
    case 'W':
    case 'X':
    case 'Y':
    case 'Z':
    case '\\':
    case ']': return static_cast<RecordFormat>(c);
    default: return std::nullopt;
  }
}

std::optional<RecordFormat> format_from_name(std::string_view name) {
  for (RecordFormat f :
       {RecordFormat::position, RecordFormat::angles, RecordFormat::matrix, RecordFormat::position_angles,
        RecordFormat::position_matrix, RecordFormat::quaternion, RecordFormat::position_quaternion})
    if (to_string(f) == name) return f;
  return std::nullopt;
}

std::string_view to_string(RecordFormat f) {
  switch (f) {
    case RecordFormat::position: return "position";
    case RecordFormat::angles: return "angles";
    case RecordFormat::matrix: return "matrix";
    case RecordFormat::position_angles: return "position_angles";
    case RecordFormat::position_matrix: return "position_matrix";
    case RecordFormat::quaternion: return "quaternion";
    case RecordFormat::position_quaternion: return "position_quaternion";
  }
  return "?";
}

std::size_t words_in(RecordFormat f) {
  switch (f) {
    case RecordFormat::position: return 3;
    case RecordFormat::angles: return 3;
    case RecordFormat::matrix: return 9;
    case RecordFormat::position_angles: return 6;
    case RecordFormat::position_matrix: return 12;
    case RecordFormat::quaternion: return 4;
    case RecordFormat::position_quaternion: return 7;
  }
  return 0;
}

bool has_position(RecordFormat f) {
  return f == RecordFormat::position || f == RecordFormat::position_angles || f == RecordFormat::position_matrix ||
         f == RecordFormat::position_quaternion;
}
bool has_orientation(RecordFormat f) { return f != RecordFormat::position; }

std::string_view to_string(RecordError e) {
  switch (e) {
    case RecordError::ok: return "ok";
    case RecordError::wrong_size: return "wrong record size";
    case RecordError::bad_phasing: return "phasing error";
    case RecordError::bad_address: return "bad FBB address";
    case RecordError::bad_rotation: return "not a rotation";
  }
  return "?";
}

std::int16_t decode_word(std::uint8_t ls, std::uint8_t ms) {
  return static_cast<std::int16_t>(static_cast<std::uint16_t>(((ms & 0x7F) << 9) | ((ls & 0x7F) << 2)));
}

void encode_word(std::int16_t w, bool first, std::uint8_t* out) {
  const auto u = static_cast<std::uint16_t>(w);
  out[0] = static_cast<std::uint8_t>(((u >> 2) & 0x7F) | (first ? 0x80 : 0));
  out[1] = static_cast<std::uint8_t>((u >> 9) & 0x7F);
}

RecordError decode_record(std::span<const std::uint8_t> b, const RecordLayout& layout, double fs, BirdRecord& out) {
  if (b.size() != layout.bytes()) return RecordError::wrong_size;
  const std::size_t n = words_in(layout.format);
  if (!(b[0] & 0x80)) return RecordError::bad_phasing;
  for (std::size_t i = 1; i < 2 * n; ++i)
    if (b[i] & 0x80) return RecordError::bad_phasing;
  std::array<double, 12> w{};
  for (std::size_t i = 0; i < n; ++i) w[i] = decode_word(b[2 * i], b[2 * i + 1]) * kWordScale;
  out = BirdRecord{};
  std::size_t k = 0;
  const RecordFormat f = layout.format;
  if (has_position(f)) {
    out.has_position = true;
    out.position_mm = Eigen::Vector3d(w[0], w[1], w[2]) * fs;
    k = 3;
  }
  if (f == RecordFormat::angles || f == RecordFormat::position_angles) {
    const double deg = std::numbers::pi;  // W/32768 x 180 deg, in radians
    out.orientation = core::quaternion_from_euler_zyx(w[k] * deg, w[k + 1] * deg, w[k + 2] * deg);
    out.has_orientation = true;
  } else if (f == RecordFormat::matrix || f == RecordFormat::position_matrix) {
    Eigen::Matrix3d r;
    for (int row = 0; row < 3; ++row)
      for (int col = 0; col < 3; ++col) r(row, col) = w[k + 3 * row + col];
    // The bird's own matrices are not exactly orthonormal: a real Flock (IGSTK's 2006
    // capture, bird 2 at 0.45 m) sent one 0.036 off. The protocol has no checksum, so this
    // bound only catches gross damage (a high bit flips an element by >= 1/16). The
    // determinant bound keeps the polar iteration away from singular matrices.
    if ((r * r.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > kMaxMatrixDeviation ||
        r.determinant() < 0.5)
      return RecordError::bad_rotation;
    out.orientation = core::canonical(Eigen::Quaterniond(core::nearest_rotation(r)).normalized());
    out.has_orientation = true;
  } else if (f == RecordFormat::quaternion || f == RecordFormat::position_quaternion) {
    const Eigen::Quaterniond qm(w[k], w[k + 1], w[k + 2], w[k + 3]);
    if (std::abs(qm.norm() - 1.0) > 2e-3) return RecordError::bad_rotation;
    out.orientation = core::canonical(qm.conjugate().normalized());
    out.has_orientation = true;
  }
  std::size_t pos = 2 * n;
  if (layout.button) out.button = b[pos++];
  if (layout.group) out.address = b[pos];
  return RecordError::ok;
}

std::array<std::uint8_t, kMaxRecordBytes> encode_record(const BirdRecord& rec, const RecordLayout& layout, double fs) {
  std::array<std::int16_t, 12> w{};
  std::size_t k = 0;
  const RecordFormat f = layout.format;
  if (has_position(f)) {
    for (int i = 0; i < 3; ++i) w[k++] = to_word(rec.position_mm[i], fs);
  }
  const Eigen::Quaterniond q = core::canonical(rec.orientation.normalized());
  if (f == RecordFormat::angles || f == RecordFormat::position_angles) {
    const Eigen::Vector3d a = core::euler_zyx_from_quaternion(q);
    for (int i = 0; i < 3; ++i) w[k++] = to_word(a[i], std::numbers::pi);
  } else if (f == RecordFormat::matrix || f == RecordFormat::position_matrix) {
    const Eigen::Matrix3d r = q.toRotationMatrix();
    for (int row = 0; row < 3; ++row)
      for (int col = 0; col < 3; ++col) w[k++] = to_word(r(row, col), 1.0);
  } else if (f == RecordFormat::quaternion || f == RecordFormat::position_quaternion) {
    const Eigen::Quaterniond m = q.conjugate();
    for (double c : {m.w(), m.x(), m.y(), m.z()}) w[k++] = to_word(c, 1.0);
  }
  std::array<std::uint8_t, kMaxRecordBytes> out{};
  for (std::size_t i = 0; i < k; ++i) encode_word(w[i], i == 0, &out[2 * i]);
  std::size_t pos = 2 * k;
  if (layout.button) out[pos++] = rec.button;
  if (layout.group) out[pos] = rec.address;
  return out;
}

void RecordFramer::set_layout(RecordLayout layout, std::uint8_t max_address) {
  layout_ = layout;
  max_address_ = max_address;
  size_ = 0;
}

}  // namespace lapnav::emtracker::bird
