# tests/CMakeLists.txt's run_loop_sanitized: the README's scene on the coarse phantom with every
# thread busy: tracker faults, the foot switch pressed, the GPIO LEDs driven, the OpenIGTLink
# server fed (its clients' side is tests/unit/test_igtl_server.cpp's).
name: sanitized run
tracker: {device: "sim:aurora?tools=2&seed=5&faults=missing=1.5:0.3,garbage=0.02", camera_sensor: "0A", instrument: "0B", filter: ../../config/filter.yaml}
video: {device: sim:scene, format: YUYV, size: 768x576, fps: 25}
calibration: {camera: world, hand_eye: world, registration: world}
patient: {ct: phantom, labels: phantom, show: [portal vein, tumour], triangle_budget: 5000}
layers: [video, labels, tools, hud]
realtime: {fifo: false, lock_memory: false, cpu_dma_latency: false}
openigtlink: {port: 18945, image_hz: 5}
controls:
  foot_switch: {device: sim, script: "0.5:01,0.6:00,1.0:02,1.1:00,1.5:04,1.6:00", pedals: {"01": toggle_overlay, "02": cycle_layers, "04": capture_pose}}
  gpio: {device: sim, script: "", leds: {ok: 1, warning: 2, fault: 3}}
world:
  seed: 5
  T_field_ct: {translation_mm: [55, -40, -405], rotation_wxyz: [0, 1, 0, 0]}
  T_sensor_camera: {translation_mm: [2, -4, 35], rotation_wxyz: [1, 0, 0, 0]}
  lens: {fx: 560, fy: 560, cx: 383.5, cy: 287.5, k1: -0.32, k2: 0.12}
