#pragma once
// A tracker served over OpenIGTLink (docs/openigtlink.md "A tracker from a server"): a
// PlusServer, 3D Slicer or any server of TRANSFORM or TDATA. The transforms it names become the
// unit's tool samples (transform_stream.hpp), so every tracker PLUS drives enters the same
// pipeline as the unit's own: the clock model, the filter, the history and the overlay's safety
// rules. The link supervisor reconnects with back-off when the server goes away.
#include <string>
#include <vector>

#include "lapnav/emtracker/tracker.hpp"
#include "lapnav/hal/clock.hpp"
#include "lapnav/igtl/transform_stream.hpp"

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
  IgtlTrackerConfig config_;
  const hal::Clock& clock_;
  std::string where_;  // igtl://HOST:PORT, for messages
  int fd_ = -1;
  TransformStream stream_;
};

}  // namespace lapnav::igtl
