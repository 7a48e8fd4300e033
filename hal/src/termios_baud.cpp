// Baud programming through termios2 (BOTHER), which takes any integer rate: the standard
// Bxxx codes stop at 4000000 but miss 14400 and NDI's 1228739 ("1.2 Mbaud",
// docs/protocols.md §1.6). Kept in its own file: <asm/termbits.h> clashes with <termios.h>.
#include <asm/termbits.h>
#include <sys/ioctl.h>

#include <cerrno>
#include <system_error>

namespace lapnav::hal {

std::error_code set_termios_baud(int fd, int baud) {
  termios2 tio{};
  if (ioctl(fd, TCGETS2, &tio) != 0) return {errno, std::system_category()};
  tio.c_cflag &= ~static_cast<tcflag_t>(CBAUD | (CBAUD << IBSHIFT));
  tio.c_cflag |= BOTHER | (BOTHER << IBSHIFT);
  tio.c_ispeed = static_cast<speed_t>(baud);
  tio.c_ospeed = static_cast<speed_t>(baud);
  if (ioctl(fd, TCSETS2, &tio) != 0) return {errno, std::system_category()};
  return {};
}

int get_termios_baud(int fd) {
  termios2 tio{};
  if (ioctl(fd, TCGETS2, &tio) != 0) return -1;
  return static_cast<int>(tio.c_ospeed);
}

}  // namespace lapnav::hal
