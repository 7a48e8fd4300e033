# The simulated liver scene: the README's main job (`lapnav run --scene config/scenes/sim-liver.yaml`).
# Every device is simulated: an NDI Aurora on a pty (the real driver reads it) and a capture
# card behind the V4L2 interface showing the simulated laparoscope's picture. The world section
# is the simulator's truth; the unit sees only what its devices and calibration files tell it.
# Paths are relative to this file's folder.
name: simulated liver

tracker:
  # serial:/dev/ttyUSB0?baud=921600, pty:/tmp/x, or sim:aurora?seed=N&faults=SPEC (sim/faults.hpp)
  # 921600 baud: an Aurora on USB with firmware 009 or later (docs/protocols.md §1.6). A BX
  # reply for two tools then takes 1 ms on the wire instead of 8 at 115200 (the device file's
  # rate), and the poll after one that found its frame again comes that much sooner.
  device: sim:aurora?tools=2&seed=3&baud=921600
  # config: ../trackers/aurora.yaml   # the device file, as for `lapnav track --config`
  camera_sensor: "0A"        # the laparoscope's sensor (port handle)
  instrument: "0B"           # a tracked instrument whose tip distance the HUD shows
  filter: ../filter.yaml     # the pose filter (core/filter/pose_filter.hpp)
  time_offset_ms: 0          # temporal calibration: the pose is taken at capture time + this

video:
  device: sim:scene          # or /dev/video0
  format: YUYV
  size: 768x576
  fps: 25

calibration:                 # files (lapnav calibrate camera / handeye, lapnav register), or
  camera: world              # "world": the simulator's truth with world.calibration_error
  hand_eye: world
  registration: world
  # temporal: temporal.yaml  # lapnav calibrate temporal's file, instead of tracker.time_offset_ms

patient:
  ct: phantom                # a CT file (DICOM folder, NRRD, NIfTI, MetaImage), or the simulated phantom
  labels: phantom            # a label map file (with label_table: its YAML), or the phantom's
  show: [portal vein, hepatic veins, tumour]   # names from the label table; absent: all
  triangle_budget: 20000     # per label (bench_liver_scene sweeps it)
  volume_ray_spacing_px: 1   # the volume layer: a ray a pixel, or one every 2..8 spread over them (bench_liver_scene)
  volume_crop: [liver, portal vein, hepatic veins, tumour]   # it casts through these labels' box only; absent: the whole CT

layers: [video, labels, tools, hud]   # and volume: the CT ray cast (docs/performance.md: its frame rate here)

safety:
  max_pose_age_ms: 100       # an older pose hides the overlay
  max_rms_mm: 1.0            # the tracker's RMS above this hides it
  video_timeout_ms: 200      # no frame this long: the "no video" screen

realtime:
  # The simulated camera draws on the capture thread with llvmpipe: under SCHED_FIFO the
  # simulator would starve the unit on two cores. The unit's own scene turns it on.
  fifo: false
  lock_memory: true
  cpu_dma_latency: true

# The operating room's controls (none in this scene). A foot switch (hid:VVVV:PPPP, hex ids) or
# GPIO chip (gpiochip0), or device: sim with a script of "SECONDS:HEXMASK" steps from the start:
# controls:
#   debounce_ms: 20
#   foot_switch: {device: sim, script: "2.0:01,2.2:00", pedals: {"01": toggle_overlay, "02": cycle_layers, "04": capture_pose}}
#   gpio: {device: gpiochip0, buttons: {"17": toggle_overlay}, leds: {ok: 22, warning: 23, fault: 24}}

# The OpenIGTLink server for 3D Slicer and PLUS (docs/openigtlink.md), off in this scene; lapnav
# run --igtl-port N serves it with these defaults. An address other than loopback is the scene's
# choice; 0.0.0.0 (every interface) needs allow_remote: true beside it.
# openigtlink:
#   bind: 127.0.0.1
#   port: 18944
#   allow_remote: false
#   max_clients: 4
#   stall_timeout_ms: 2000    # a client that takes nothing this long is disconnected
#   image_hz: 0               # IMAGE messages of the video a second (at most one per frame); 0: none
#   image_format: rgb         # or grey
#   image_depth_mm: 100       # the image's plane in the camera's frame
#   image_undistorted: true   # by the scene's lens; false: as captured

world:
  seed: 3
  phantom: coarse            # 2 mm voxels; full: the thesis' 512 x 512 x 90 at 0.7 mm
  # The patient supine under the field generator: the CT's posterior (y) and superior (z) point
  # away from and along it; the liver's centre ~280 mm from the generator.
  T_field_ct: {translation_mm: [55, -40, -405], rotation_wxyz: [0, 1, 0, 0]}
  breathing: {amplitude_mm: 0, period_s: 4}
  # The sensor 35 mm behind the lens on the scope's shaft, 8 degrees off its axes.
  T_sensor_camera: {translation_mm: [2, -4, 35], rotation_wxyz: [0.997564050, 0.041853884, 0.055805179, 0]}
  lens: {fx: 560, fy: 560, cx: 383.5, cy: 287.5, k1: -0.32, k2: 0.12, p1: 0, p2: 0, k3: 0}
  tracker_noise: {position_sigma_mm: 0.2, rotation_sigma_deg: 0.06}
  video: {timestamp_jitter_us: 150, drop_probability: 0, unplug_after_s: -1}
  # What the unit's calibrations get wrong (seeded directions): a good hand-eye and registration.
  calibration_error: {seed: 1, hand_eye_mm: 0.5, hand_eye_deg: 0.2, registration_mm: 1.0, registration_deg: 0.3, focal_percent: 0.5}
