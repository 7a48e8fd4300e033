add_library(sim
  src/lockstep_clock.cpp
  src/trajectory.cpp
  src/world.cpp
  src/overlay_truth.cpp
  src/sim_controls.cpp
  src/sample_stream.cpp
  src/sim_capture_card.cpp
  src/test_pattern.cpp
  src/calibration_target.cpp
  src/calibration_scenes.cpp
  src/faults.cpp
  src/serial_device_emulator.cpp
  src/aurora_emulator.cpp
  src/bird_emulator.cpp
  src/ndi_capture_replay.cpp
  src/serial_replay.cpp
  src/dicom_writer.cpp
  src/liver_phantom.cpp
  src/scene_camera.cpp)
target_include_directories(sim PUBLIC include)
target_link_libraries(sim PUBLIC hal core core_hand_eye core_mesh emtracker_codec io render PRIVATE lapnav::opencv_imgproc lapnav::gdcm)
