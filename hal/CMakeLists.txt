add_library(hal
  src/monotonic_clock.cpp
  src/posix_serial_port.cpp
  src/termios_baud.cpp
  src/pty.cpp
  src/poll_readable.cpp
  src/usb_discovery.cpp
  src/linux_video_device.cpp
  src/realtime.cpp
  src/systemd_notify.cpp
  src/hid_input.cpp
  src/gpio_lines.cpp
  src/stop_signal.cpp)
target_include_directories(hal PUBLIC include)
target_link_libraries(hal PUBLIC Threads::Threads PRIVATE PkgConfig::LIBUSB PkgConfig::HIDAPI PkgConfig::GPIOD)
