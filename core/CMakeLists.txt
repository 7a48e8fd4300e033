# Pure computation, no I/O, no globals (docs/architecture.md "Layers"): geometry, the pose filter, time.
add_library(core
  src/check.cpp
  src/geometry/rotation.cpp
  src/geometry/pose.cpp
  src/geometry/frame_graph.cpp
  src/filter/chi_square.cpp
  src/filter/filtered_pose.cpp
  src/filter/fixed_lag_smoother.cpp
  src/filter/measurement_noise.cpp
  src/filter/pose_filter.cpp
  src/time/pose_history.cpp
  src/time/tool_tracking.cpp
  src/time/clock_alignment.cpp
  src/camera/camera_model.cpp
  src/camera/undistortion.cpp
  src/calib/pattern.cpp
  src/calib/pivot_calibration.cpp
  src/calib/temporal_calibration.cpp
  src/registration/point_registration.cpp
  src/registration/overlay_error.cpp
  src/registration/digitisation.cpp
  src/registration/marker_detection.cpp
  src/volume/volume.cpp
  src/volume/labels.cpp
  src/pipeline/log_histogram.cpp
  src/pipeline/overlay_gate.cpp
  src/pipeline/controls.cpp
  src/pipeline/noise_warning.cpp)
target_include_directories(core PUBLIC include)
target_link_libraries(core PUBLIC Eigen3::Eigen)

# Calibration against OpenCV's calib3d (docs/architecture.md "Layers": core may use OpenCV's math modules).
add_library(core_calib src/calib/target_detection.cpp src/calib/charuco.cpp src/calib/view_guide.cpp src/calib/camera_calibration.cpp
            src/calib/fisheye_fit.cpp src/calib/hand_eye_opencv.cpp)
add_library(core_hand_eye src/calib/hand_eye.cpp src/calib/hand_eye_images.cpp)
target_link_libraries(core_hand_eye PUBLIC core)
target_link_libraries(core_calib PUBLIC core core_hand_eye lapnav::opencv_calib3d)
if(TARGET lapnav::opencv_aruco)
  target_link_libraries(core_calib PUBLIC lapnav::opencv_aruco)
  target_compile_definitions(core_calib PUBLIC LAPNAV_HAVE_ARUCO)
endif()

# Label surfaces: extraction and smoothing here, decimation by meshoptimizer; distances to them.
add_library(core_mesh src/volume/label_surface.cpp src/volume/nearest_surface.cpp)
target_link_libraries(core_mesh PUBLIC core PRIVATE meshoptimizer::meshoptimizer)
