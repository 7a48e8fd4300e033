# NDI Aurora session settings (lapnav track --config). Timeouts in milliseconds.
aurora:
  baud: 115200            # 9600, 14400, 19200, 38400, 57600, 115200, 230400, 921600, 1228739
  hardware_flow_control: false
  reply: bx               # bx (binary) or tx (ASCII; some firmware needs it)
  probe_timeout_ms: 1000
  reset_timeout_ms: 10000
  init_timeout_ms: 5000
  tracking_timeout_ms: 100
