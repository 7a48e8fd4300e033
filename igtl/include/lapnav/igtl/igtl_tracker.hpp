#pragma once
// A tracker served over OpenIGTLink (docs/openigtlink.md "A tracker from a server"): a
// PlusServer, 3D Slicer or any server of TRANSFORM or TDATA. The transforms it names become the
// unit's tool samples, so every tracker PLUS drives enters the same pipeline as the unit's own:
// the clock model, the filter, the history and the overlay's safety rules. A tool is named by its
// transform's name less "ToTracker" (StylusToTracker: Stylus). A STATUS of that name whose code
// is not OK makes the tool missing until its next TRANSFORM. The link supervisor reconnects with
// back-off when the server goes away.
#include <string>
#include <vector>

#include "lapnav/core/time/clock_alignment.hpp"
#include "lapnav/emtracker/tracker.hpp"
#include "lapnav/hal/clock.hpp"

namespace lapnav::igtl {

struct IgtlTrackerConfig {
  std::string host = "127.0.0.1";
  int port = 18944;
  std::vector<std::string> transforms;  // the names taken; others are passed over
  std::int64_t connect_timeout_ns = hal::kNsPerS;
  std::int64_t read_wait_ns = 5 * hal::kNsPerMs;  // the longest read() waits for bytes
};

// "igtl://HOST:PORT?transform=A,B" (docs/devices.md); refusals name the part that is wrong.
core::Result<IgtlTrackerConfig> parse_igtl_uri(std::string_view uri);
// A transform's tool name: StylusToTracker -> Stylus.
std::string tool_name(std::string_view transform);

class IgtlTracker final : public emtracker::Tracker {
 public:
  IgtlTracker(IgtlTrackerConfig config, const hal::Clock& clock);
  ~IgtlTracker() override;
  core::Status open() override;  // connects
  core::Status start() override { return {}; }
  core::Result<std::size_t> read(std::span<core::ToolSample> out) override;
  void stop() override;  // disconnects
  std::string_view protocol() const override { return "openigtlink"; }

 private:
  // One whole message at input_[0]: its samples appended to out from n.
  void take(std::span<const std::uint8_t> message, std::int64_t t_receive_ns, std::span<core::ToolSample> out,
            std::size_t& n);
  void emit(std::string_view transform, const Eigen::Matrix4d* matrix, std::uint64_t stamp, std::int64_t t_receive_ns,
            std::span<core::ToolSample> out, std::size_t& n);

  IgtlTrackerConfig config_;
  const hal::Clock& clock_;
  std::string where_;  // igtl://HOST:PORT, for messages
  int fd_ = -1;
  std::vector<std::uint8_t> input_;
  std::uint64_t skip_ = 0;        // bytes of a message passed over, still to come
  std::int64_t received_ns_ = 0;  // when the newest bytes came
  core::ClockAlignment alignment_;
  std::uint32_t frame_ = 0;
};

}  // namespace lapnav::igtl
