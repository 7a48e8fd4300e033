#include "lapnav/record/recording_serial_port.hpp"

#include <cstdio>

namespace lapnav::record {

namespace {

const Schema kSerialEventSchema{"lapnav.SerialEvent", "jsonschema",
                                R"({"type":"object","properties":{"event":{"type":"string"},"baud":{"type":"integer"},)"
                                R"("hardware_flow_control":{"type":"boolean"},"error":{"type":"string"}}})"};

// The bytes as they crossed: no schema, the message is the bytes.
const Schema kNoSchema{};

}  // namespace

RecordingSerialPort::RecordingSerialPort(hal::SerialPort& port, SessionRecorder& recorder, const hal::Clock& clock)
    : port_(port),
      recorder_(recorder),
      clock_(clock),
      tx_(recorder.channel(kSerialTxTopic, kNoSchema, "lapnav.serial")),
      rx_(recorder.channel(kSerialRxTopic, kNoSchema, "lapnav.serial")),
      events_(recorder.channel(kSerialEventsTopic, kSerialEventSchema, "json")) {}

void RecordingSerialPort::event(const char* what, const hal::SerialSettings* settings, std::error_code error) {
  char text[256];
  int n = std::snprintf(text, sizeof text, R"({"event":"%s")", what);
  if (settings)
    n += std::snprintf(text + n, sizeof text - n, R"(,"baud":%d,"hardware_flow_control":%s)", settings->baud,
                       settings->hardware_flow_control ? "true" : "false");
  if (error) n += std::snprintf(text + n, sizeof text - n, R"(,"error":"%s")", error.message().c_str());
  n += std::snprintf(text + n, sizeof text - n, "}");
  const auto t = clock_.now_ns();
  recorder_.record(events_, event_sequence_++, t, t,
                   std::span(reinterpret_cast<const std::uint8_t*>(text), static_cast<std::size_t>(n)));
}

std::error_code RecordingSerialPort::open(const hal::SerialSettings& settings) {
  const auto e = port_.open(settings);
  event("open", &settings, e);
  return e;
}

void RecordingSerialPort::close() {
  port_.close();
  event("close", nullptr, {});
}

std::error_code RecordingSerialPort::configure(const hal::SerialSettings& settings) {
  const auto e = port_.configure(settings);
  event("configure", &settings, e);
  return e;
}

hal::IoResult RecordingSerialPort::write(std::span<const std::uint8_t> bytes) {
  const auto t = clock_.now_ns();
  const auto r = port_.write(bytes);
  if (r.bytes > 0) recorder_.record(tx_, tx_sequence_++, t, t, bytes.first(r.bytes));
  if (r.error) event("write_error", nullptr, r.error);
  return r;
}

hal::IoResult RecordingSerialPort::read(std::span<std::uint8_t> out, std::chrono::milliseconds timeout) {
  const auto r = port_.read(out, timeout);
  const auto t = clock_.now_ns();
  if (r.bytes > 0) recorder_.record(rx_, rx_sequence_++, t, t, out.first(r.bytes));
  if (r.error) event("read_error", nullptr, r.error);
  return r;
}

std::error_code RecordingSerialPort::flush_input() {
  const auto e = port_.flush_input();
  event("flush_input", nullptr, e);
  return e;
}

std::error_code RecordingSerialPort::send_break() {
  const auto e = port_.send_break();
  event("break", nullptr, e);
  return e;
}

std::error_code RecordingSerialPort::set_rts(bool asserted) {
  const auto e = port_.set_rts(asserted);
  event(asserted ? "rts_on" : "rts_off", nullptr, e);
  return e;
}

}  // namespace lapnav::record
