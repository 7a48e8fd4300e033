#pragma once
// ROS 2's CDR (OMG XCDR1, little-endian): a four-byte encapsulation header, then each field aligned
// to its own size, counted from after the header; strings carry their terminating NUL in their
// length; sequences a uint32 count. And the ros2msg definitions the messages' schemas share.
#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <string_view>

namespace lapnav::record::cdr {

inline constexpr std::uint8_t kLittleEndianHeader[4] = {0x00, 0x01, 0x00, 0x00};

// std_msgs/Header and builtin_interfaces/Time, as a schema's text appends its dependencies.
inline constexpr const char* kHeaderDefinitions =
    "================================================================================\n"
    "MSG: std_msgs/Header\n"
    "builtin_interfaces/Time stamp\n"
    "string frame_id\n"
    "================================================================================\n"
    "MSG: builtin_interfaces/Time\n"
    "int32 sec\n"
    "uint32 nanosec\n";

// Writes into `out`, or with an empty `out` only counts the bytes it would write.
class Writer {
 public:
  explicit Writer(std::span<std::uint8_t> out = {}) : out_(out) { raw(kLittleEndianHeader, 4); }
  void u8(std::uint8_t v) { raw(&v, 1); }
  void u32(std::uint32_t v) { aligned(&v, 4); }
  void i32(std::int32_t v) { aligned(&v, 4); }
  void f64(double v) { aligned(&v, 8); }
  // builtin_interfaces/Time from CLOCK_MONOTONIC ns.
  void stamp(std::int64_t t_ns) {
    i32(static_cast<std::int32_t>(t_ns / 1'000'000'000));
    u32(static_cast<std::uint32_t>(t_ns % 1'000'000'000));
  }
  void str(std::string_view s) {
    u32(static_cast<std::uint32_t>(s.size() + 1));
    raw(s.data(), s.size());
    u8(0);
  }
  // A uint8 sequence; `data` is read only when writing.
  void bytes(const std::uint8_t* data, std::size_t n) {
    u32(static_cast<std::uint32_t>(n));
    raw(data, n);
  }
  std::size_t size() const { return pos_; }

 private:
  void aligned(const void* v, std::size_t n) {
    while ((pos_ - 4) % n != 0) u8(0);
    raw(v, n);
  }
  void raw(const void* v, std::size_t n) {
    if (!out_.empty() && n > 0) std::memcpy(out_.data() + pos_, v, n);
    pos_ += n;
  }
  std::span<std::uint8_t> out_;
  std::size_t pos_ = 0;
};

// Reads what Writer wrote; every read past the end fails (and stays failed).
class Reader {
 public:
  explicit Reader(std::span<const std::uint8_t> in) : in_(in) {
    ok_ = in.size() >= 4 && in[0] == 0x00 && in[1] == 0x01;
    pos_ = 4;
  }
  bool ok() const { return ok_; }
  std::uint8_t u8() {
    std::uint8_t v = 0;
    raw(&v, 1);
    return v;
  }
  std::uint32_t u32() { return aligned<std::uint32_t>(); }
  std::int32_t i32() { return aligned<std::int32_t>(); }
  double f64() { return aligned<double>(); }
  // builtin_interfaces/Time back to ns; fails on a nanosec field of a second or more.
  std::int64_t stamp() {
    const std::int64_t sec = i32();
    const std::uint32_t nanosec = u32();
    if (nanosec >= 1'000'000'000) fail();
    return sec * 1'000'000'000 + nanosec;
  }
  std::string str() {
    const std::uint32_t n = u32();
    if (!ok_ || n == 0 || n > in_.size() - pos_) return fail(), std::string();
    std::string s(reinterpret_cast<const char*>(in_.data() + pos_), n - 1);
    pos_ += n;
    return s;
  }
  std::span<const std::uint8_t> bytes() {
    const std::uint32_t n = u32();
    if (!ok_ || n > in_.size() - pos_) return fail(), std::span<const std::uint8_t>();
    auto b = in_.subspan(pos_, n);
    pos_ += n;
    return b;
  }

 private:
  void fail() { ok_ = false; }
  template <class T>
  T aligned() {
    while (ok_ && (pos_ - 4) % sizeof(T) != 0) u8();
    T v{};
    raw(&v, sizeof v);
    return v;
  }
  void raw(void* v, std::size_t n) {
    if (!ok_ || n > in_.size() - pos_) return fail();
    std::memcpy(v, in_.data() + pos_, n);
    pos_ += n;
  }
  std::span<const std::uint8_t> in_;
  std::size_t pos_ = 0;
  bool ok_ = false;
};

}  // namespace lapnav::record::cdr
