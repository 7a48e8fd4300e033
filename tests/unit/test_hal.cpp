// hal against the real kernel: pty pairs, termios rates (standard and BOTHER), exclusive
// opens, hang-up as an error, and the sysfs walk of USB discovery on a fabricated tree.
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>

#include "lapnav/hal/posix_serial_port.hpp"
#include "lapnav/hal/pty.hpp"
#include "lapnav/hal/systemd_notify.hpp"
#include "lapnav/hal/usb_discovery.hpp"
#include "lapnav/hal/video_device.hpp"

#include <linux/videodev2.h>

using namespace lapnav::hal;
namespace fs = std::filesystem;

TEST(Pty, BytesFlowBothWaysAndTheHostRateIsVisible) {
  PtyDevice dev;
  ASSERT_FALSE(dev.open());
  PosixSerialPort port(dev.slave_path());
  for (int baud : {9600, 115200, 921600, 1228739, 14400}) {  // the last two need BOTHER
    ASSERT_FALSE(port.open({baud, baud == 921600})) << baud;
    EXPECT_EQ(dev.host_baud(), baud);
    const std::uint8_t out[] = {'I', 'N', 'I', 'T', '\r', 0x00, 0xC4, 0xFF};
    ASSERT_FALSE(port.write(out).error);
    std::uint8_t in[16];
    std::size_t got = 0;
    while (got < sizeof out) got += dev.read({in + got, sizeof in - got}, std::chrono::milliseconds(200)).bytes;
    EXPECT_EQ(0, std::memcmp(in, out, sizeof out));  // raw: no CR translation, 8 bits clean
    ASSERT_FALSE(dev.write(std::span<const std::uint8_t>(out, 3)).error);
    const auto r = port.read(in, std::chrono::milliseconds(200));
    EXPECT_EQ(r.bytes, 3u);
    port.close();
  }
}

TEST(SerialPort, ReadTimesOutWithoutDataAndRefusesOddRates) {
  PtyDevice dev;
  ASSERT_FALSE(dev.open());
  PosixSerialPort port(dev.slave_path());
  EXPECT_TRUE(port.open({12345, false}));  // not a tracker rate
  ASSERT_FALSE(port.open({115200, false}));
  std::uint8_t in[4];
  const auto r = port.read(in, std::chrono::milliseconds(30));
  EXPECT_FALSE(r.error);
  EXPECT_EQ(r.bytes, 0u);
  EXPECT_TRUE(port.set_rts(true));  // a pty has no modem lines: an error, not a silent no-op
}

TEST(SerialPort, SecondOpenIsBusyAndHangUpIsAnError) {
  PtyDevice dev;
  ASSERT_FALSE(dev.open());
  PosixSerialPort a(dev.slave_path()), b(dev.slave_path());
  ASSERT_FALSE(a.open({9600, false}));
  EXPECT_EQ(b.open({9600, false}), std::make_error_code(std::errc::device_or_resource_busy));
  dev.close();  // cable pull
  std::uint8_t in[4];
  EXPECT_TRUE(a.read(in, std::chrono::milliseconds(100)).error);
}

TEST(UsbDiscovery, MapsUsbSerialAndCdcAcmInterfacesToTtyNodes) {
  const fs::path root = fs::temp_directory_path() / ("lapnav-sysfs-" + std::to_string(getpid()));
  fs::create_directories(root / "bus/usb/devices/1-1.2/1-1.2:1.0/ttyUSB3");
  fs::create_directories(root / "bus/usb/devices/1-1.2/1-1.2:1.1/ttyUSB4");
  fs::create_directories(root / "bus/usb/devices/2-3/2-3:1.0/tty/ttyACM0");
  fs::create_directories(root / "bus/usb/devices/2-3/power");
  EXPECT_EQ(tty_nodes_for_usb_device(root, "1-1.2"), (std::vector<std::string>{"/dev/ttyUSB3", "/dev/ttyUSB4"}));
  EXPECT_EQ(tty_nodes_for_usb_device(root, "2-3"), (std::vector<std::string>{"/dev/ttyACM0"}));
  EXPECT_TRUE(tty_nodes_for_usb_device(root, "9-9").empty());
  fs::remove_all(root);
}

TEST(UsbDiscovery, TheUdevRulesGrantAccessToExactlyTheIdsDiscoveryLooksFor) {
  std::ifstream rules(LAPNAV_SOURCE_DIR "/config/udev/99-lapnav-trackers.rules");
  ASSERT_TRUE(rules);
  std::set<std::pair<unsigned, unsigned>> in_rules, in_code;
  const std::regex tty_rule(
      R"re(SUBSYSTEM=="tty".*idVendor\}=="([0-9a-f]{4})".*idProduct\}=="([0-9a-f]{4})".*GROUP="dialout")re");
  for (std::string line; std::getline(rules, line);) {
    std::smatch m;
    if (std::regex_search(line, m, tty_rule))
      in_rules.insert({std::stoul(m[1].str(), nullptr, 16), std::stoul(m[2].str(), nullptr, 16)});
  }
  for (const auto& id : known_tracker_usb_ids()) in_code.insert({id.vendor, id.product});
  EXPECT_EQ(in_rules, in_code);
  EXPECT_EQ(in_code.count({0x0403, 0x6001}), 1u);  // FTDI FT232
}

// The Linux video backend against the real kernel: no V4L2 device exists here, so what can
// be checked is that kernel errors come back as -errno and nothing is left open.
TEST(LinuxVideoDevice, KernelErrorsComeBackAsNegativeErrno) {
  lapnav::hal::LinuxVideoDevice dev;
  v4l2_capability cap{};
  EXPECT_EQ(dev.ioctl(VIDIOC_QUERYCAP, &cap), std::errc::bad_file_descriptor);  // not open
  EXPECT_EQ(dev.open("/dev/video-lapnav-absent"), std::errc::no_such_file_or_directory);
  EXPECT_FALSE(dev.is_open());
  ASSERT_FALSE(dev.open("/dev/null"));  // a character device that is no video device
  EXPECT_EQ(dev.ioctl(VIDIOC_QUERYCAP, &cap), std::errc::inappropriate_io_control_operation);
  dev.close();
  EXPECT_FALSE(dev.is_open());
  EXPECT_EQ(dev.poll(0), std::errc::bad_file_descriptor);
}

// The service manager's side of sd_notify, played by a datagram socket of the test's own: what
// the unit sends arrives as sent, the watchdog is pinged at half its interval, and the abstract
// namespace ('@') works as a path does.
TEST(ServiceNotifier, SendsStatesAndPingsTheWatchdogAtHalfItsInterval) {
  for (const bool abstract : {false, true}) {
    const std::string name =
        abstract ? "@lapnav-notify-test-" + std::to_string(getpid())
                 : (std::filesystem::temp_directory_path() / ("lapnav-notify-" + std::to_string(getpid()))).string();
    std::filesystem::remove(name);
    const int manager = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    ASSERT_GE(manager, 0);
    sockaddr_un at{};
    at.sun_family = AF_UNIX;
    std::memcpy(at.sun_path, name.data(), name.size());
    if (abstract) at.sun_path[0] = '\0';
    ASSERT_EQ(
        ::bind(manager, reinterpret_cast<sockaddr*>(&at), static_cast<socklen_t>(sizeof(sa_family_t) + name.size())), 0)
        << std::strerror(errno);
    ::setenv("NOTIFY_SOCKET", name.c_str(), 1);
    ::setenv("WATCHDOG_USEC", "200000", 1);
    ServiceNotifier notifier;
    ::unsetenv("NOTIFY_SOCKET");
    ::unsetenv("WATCHDOG_USEC");
    ASSERT_TRUE(notifier.active());
    EXPECT_EQ(notifier.watchdog_interval_ns(), 200'000'000);
    const auto receive = [&] {
      char buf[64];
      const ssize_t n = ::recv(manager, buf, sizeof buf, MSG_DONTWAIT);
      return n < 0 ? std::string("(nothing)") : std::string(buf, static_cast<std::size_t>(n));
    };
    EXPECT_TRUE(notifier.notify("READY=1"));
    EXPECT_EQ(receive(), "READY=1");
    notifier.keep_alive(1'000'000'000);
    EXPECT_EQ(receive(), "WATCHDOG=1");
    notifier.keep_alive(1'099'000'000);  // under half the interval since the last ping
    EXPECT_EQ(receive(), "(nothing)");
    notifier.keep_alive(1'100'000'000);
    EXPECT_EQ(receive(), "WATCHDOG=1");
    ::close(manager);
    if (!abstract) std::filesystem::remove(name);
  }
}

TEST(ServiceNotifier, WithoutAServiceManagerItDoesNothing) {
  ::unsetenv("NOTIFY_SOCKET");
  ServiceNotifier notifier;
  EXPECT_FALSE(notifier.active());
  EXPECT_FALSE(notifier.notify("READY=1"));
  notifier.keep_alive(1);  // no watchdog: nothing to do, nothing to fail
}
