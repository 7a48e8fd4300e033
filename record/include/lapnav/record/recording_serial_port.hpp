#pragma once
// A serial port that records what crosses it (docs/recording.md "Streams"): every write on
// /serial/tx and every read on /serial/rx as the bytes themselves, at the host time of the call
// (a write's start, a read's return); and opening, settings, breaks, flushes, errors and closing
// on /serial/events as JSON. A replay feeds /serial/rx back to the same driver. The driver
// sees the port it wraps, unchanged.
#include <cstdint>

#include "lapnav/hal/clock.hpp"
#include "lapnav/hal/serial_port.hpp"
#include "lapnav/record/session_recorder.hpp"

namespace lapnav::record {

inline constexpr const char* kSerialTxTopic = "/serial/tx";
inline constexpr const char* kSerialRxTopic = "/serial/rx";
inline constexpr const char* kSerialEventsTopic = "/serial/events";

class RecordingSerialPort final : public hal::SerialPort {
 public:
  RecordingSerialPort(hal::SerialPort& port, SessionRecorder& recorder, const hal::Clock& clock);

  std::error_code open(const hal::SerialSettings& settings) override;
  void close() override;
  bool is_open() const override { return port_.is_open(); }
  std::error_code configure(const hal::SerialSettings& settings) override;
  const hal::SerialSettings& settings() const override { return port_.settings(); }
  hal::IoResult write(std::span<const std::uint8_t> bytes) override;
  hal::IoResult read(std::span<std::uint8_t> out, std::chrono::milliseconds timeout) override;
  std::error_code flush_input() override;
  std::error_code send_break() override;
  std::error_code set_rts(bool asserted) override;
  const std::string& path() const override { return port_.path(); }

 private:
  void event(const char* what, const hal::SerialSettings* settings, std::error_code error);

  hal::SerialPort& port_;
  SessionRecorder& recorder_;
  const hal::Clock& clock_;
  SessionRecorder::ChannelId tx_, rx_, events_;
  std::uint32_t tx_sequence_ = 0, rx_sequence_ = 0, event_sequence_ = 0;
};

}  // namespace lapnav::record
