#pragma once
// Results as values (docs/architecture.md "Errors": no exceptions on the real-time path). An Error carries a
// kind for code to branch on and one sentence for the person reading it.
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>

namespace lapnav::core {

enum class ErrorKind {
  invalid_argument,  // bad config or command line value
  port_permission,   // EACCES on the serial device
  port_not_found,    // no such device node
  port_busy,         // another process holds the port
  port_io,           // read/write failed: cable pulled, device gone
  no_answer,         // nothing came back: wrong port, device off
  garbled,           // bytes came back but never decoded: wrong baud, other device
  device_error,      // the device answered with an error code
  timeout,           // one reply did not arrive in time
  protocol,          // a reply that cannot be what the device sends
  unsupported,       // the device or host cannot do what was asked
  not_found,         // what was looked for (a pattern in an image) is not there
  ill_conditioned,   // the data cannot determine the answer (too few views, degenerate motion)
};

struct Error {
  ErrorKind kind;
  std::string message;
  int device_code = -1;  // e.g. NDI ERRORxx, when kind == device_error
};

// Input that is not what was expected (a file, a config, a command line, a device's reply, a
// peer): its one sentence, `where: what` when given a place.
inline Error invalid(std::string message) { return Error{ErrorKind::invalid_argument, std::move(message)}; }
inline Error invalid(std::string_view where, std::string_view what) {
  std::string m(where);
  m.append(": ").append(what);
  return invalid(std::move(m));
}

template <class T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}      // NOLINT: implicit by design
  Result(Error error) : v_(std::move(error)) {}  // NOLINT
  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }
  T& value() { return std::get<0>(v_); }
  const T& value() const { return std::get<0>(v_); }
  const Error& error() const { return std::get<1>(v_); }

 private:
  std::variant<T, Error> v_;
};

template <>
class [[nodiscard]] Result<void> {
 public:
  Result() = default;
  Result(Error error) : e_(std::move(error)) {}  // NOLINT
  bool ok() const { return !e_; }
  explicit operator bool() const { return ok(); }
  const Error& error() const { return *e_; }

 private:
  std::optional<Error> e_;
};
using Status = Result<void>;

}  // namespace lapnav::core
