# Pure computation, no I/O, no globals (DESIGN.md): geometry, the pose filter, time.
add_library(core
  src/rotation.cpp
  src/pose.cpp
  src/frame_graph.cpp)
target_include_directories(core PUBLIC include)
target_link_libraries(core PUBLIC Eigen3::Eigen)
