# The appliance: what the lapnav commands are built from (docs/architecture.md "Layers"): the
# real-time loop and its threads, per-tool tracking, the scene and config readers, the
# simulated devices' wiring, the calibration sessions, the run's frame log and report.
add_library(appliance src/calibration_session.cpp src/camera_views.cpp src/device_uri.cpp
  src/filter_config.cpp src/frame_log.cpp src/guidance_image.cpp src/label_table.cpp src/overlay_layers.cpp src/plus_export.cpp
  src/result_files.cpp src/run_controls.cpp src/run_devices.cpp src/run_igtl.cpp src/run_loop.cpp src/run_recording.cpp src/run_report.cpp
  src/scene_assets.cpp src/scene_config.cpp src/session_replay.cpp src/simulated_tracker.cpp src/tracker_config.cpp
  src/tracker_link.cpp src/truth_scoring.cpp src/video_source.cpp src/yaml_fields.cpp)
target_include_directories(appliance PUBLIC include)
target_link_libraries(appliance PUBLIC emtracker camera sim render core_mesh io record igtl core_calib core_hand_eye hal yaml-cpp
                      PRIVATE spdlog::spdlog nlohmann_json::nlohmann_json OpenSSL::Crypto)
if(TARGET camera_libcamera)
  target_link_libraries(appliance PUBLIC camera_libcamera)
endif()
