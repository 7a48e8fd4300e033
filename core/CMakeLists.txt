# Pure computation, no I/O, no globals (DESIGN.md): geometry, the pose filter, time.
add_library(core
  src/geometry/rotation.cpp
  src/geometry/pose.cpp
  src/geometry/frame_graph.cpp
  src/filter/chi_square.cpp
  src/filter/filtered_pose.cpp
  src/filter/pose_filter.cpp
  src/time/pose_history.cpp
  src/time/clock_alignment.cpp
  src/camera/camera_model.cpp)
target_include_directories(core PUBLIC include)
target_link_libraries(core PUBLIC Eigen3::Eigen)
