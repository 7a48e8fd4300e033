#pragma once
// A serial device that plays a session recording back to the host's unchanged driver through a
// pty (docs/recording.md "Replay"). The recording holds what the driver wrote and what each of
// its reads returned, with host times. The device expects the driver's writes in their recorded
// order and writes each recorded read's bytes when that read returned in the recording, so the
// driver's reads return the same bytes at the same times. A cable pull in the recording (a read
// or write that failed, until the driver opened the port again) closes the pty for as long.
// Times are the recording's plus one offset, taken when the driver's first command arrives: a
// replay keeps every interval of the recording however long the unit took to start. Bytes from
// the driver other than the recording's end the replay: the device falls silent and says where.
#include <atomic>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "lapnav/hal/clock.hpp"
#include "lapnav/hal/pty.hpp"

namespace lapnav::sim {

struct RecordedSerialEvent {
  enum class Kind {
    host_wrote,  // the driver's bytes, expected
    host_read,   // bytes a read of the driver returned, sent
    line_lost,   // the line failed (the pty closes)
    line_back,   // the port can be opened again (the pty is re-created)
  };
  Kind kind = Kind::host_read;
  std::int64_t t_ns = 0;  // on the recording's clock
  std::vector<std::uint8_t> bytes;
};

class SerialReplay {
 public:
  // `link`: the path the host opens, kept across a replayed cable pull.
  SerialReplay(const hal::Clock& clock, std::vector<RecordedSerialEvent> events, std::string link);
  std::error_code open();
  const std::string& port_path() const { return link_; }
  // Serves the host until `stop`; after the recording's last event, only listens.
  void run(const std::atomic<bool>& stop);

  // The recording's time plus this is the clock's, once the driver's first command arrived.
  std::optional<std::int64_t> offset_ns() const;
  // Empty while the driver has written what the recording holds; else where it first did not,
  // and when (on the clock).
  std::string diverged(std::int64_t* t_ns = nullptr) const;
  std::size_t events_played() const { return played_.load(); }

 private:
  // Sleeps until the event's time (in short steps, so that `stop` is seen).
  bool wait_for(std::int64_t recorded_t_ns, const std::atomic<bool>& stop);
  // Reads the driver's bytes until `expected` came; false on `stop` or other bytes.
  bool expect(const RecordedSerialEvent& e, const std::atomic<bool>& stop);
  void anchor(std::int64_t recorded_t_ns);

  const hal::Clock& clock_;
  std::vector<RecordedSerialEvent> events_;
  std::string link_;
  hal::PtyDevice pty_;
  std::vector<std::uint8_t> pending_;  // the driver's bytes not yet matched
  std::atomic<std::int64_t> offset_ns_{0};
  std::atomic<bool> anchored_{false};
  std::atomic<std::size_t> played_{0};
  mutable std::mutex mutex_;
  std::string diverged_;
  std::int64_t diverged_ns_ = 0;
};

// The events of a recording's /serial/tx, /serial/rx and /serial/events streams, in the order
// they were recorded: a failed read or write loses the line, and it is back once the driver's
// next open succeeds (from just after the driver's last failed try).
class SerialEventsBuilder {
 public:
  void wrote(std::int64_t t_ns, std::span<const std::uint8_t> bytes);
  void read(std::int64_t t_ns, std::span<const std::uint8_t> bytes);
  // A /serial/events row: what happened, and whether it failed.
  void event(std::int64_t t_ns, const std::string& what, bool failed);
  std::vector<RecordedSerialEvent> take() { return std::move(events_); }
  bool any_written() const { return wrote_; }

 private:
  std::vector<RecordedSerialEvent> events_;
  bool lost_ = false, wrote_ = false;
  std::int64_t last_try_ns_ = 0;
};

}  // namespace lapnav::sim
