#include <cerrno>
#include <string>

#include "lapnav/emtracker/tracker.hpp"

namespace lapnav::emtracker {

core::Status open_serial_port(hal::SerialPort& port, const hal::SerialSettings& settings) {
  using core::ErrorKind;
  const std::string& p = port.path();
  if (!hal::is_supported_baud(settings.baud))
    return core::invalid(std::to_string(settings.baud) +
                         " baud is not a rate the trackers use (9600, 14400, 19200, 38400, 57600, 115200, "
                         "230400, 921600, 1228739; birds also 2400, 4800)");
  const std::error_code ec = port.open(settings);
  if (!ec) return {};
  switch (ec.value()) {
    case EACCES:
    case EPERM:
      return core::Error{ErrorKind::port_permission,
                         "permission denied opening " + p +
                             ": add the user to the 'dialout' group (sudo usermod -aG dialout $USER, then log in "
                             "again) or install config/udev/99-lapnav-trackers.rules"};
    case ENOENT:
    case ENODEV:
    case ENXIO:
      return core::Error{ErrorKind::port_not_found,
                         p + " does not exist: is the tracker plugged in? 'lapnav track --port auto' lists the "
                             "USB-serial ports found"};
    case EBUSY:
      return core::Error{ErrorKind::port_busy,
                         p + " is busy: another program has it open (another lapnav, a terminal, ModemManager)"};
    case EINVAL:
      return core::Error{ErrorKind::unsupported,
                         "the serial driver of " + p + " refused " + std::to_string(settings.baud) + " baud"};
    default: return core::Error{ErrorKind::port_io, "cannot open " + p + ": " + ec.message()};
  }
}

core::Error port_io_error(const hal::SerialPort& port, std::error_code ec) {
  return core::Error{core::ErrorKind::port_io,
                     port.path() + ": " + ec.message() + " (cable pulled or device switched off?)"};
}

}  // namespace lapnav::emtracker
