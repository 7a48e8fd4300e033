# OpenIGTLink (docs/openigtlink.md): the unit's server for 3D Slicer, PLUS and their
# peers, and a tracker served by them; messages packed and read by the protocol's reference
# implementation.
add_library(igtl src/igtl_tracker.cpp src/messages.cpp src/request_reader.cpp src/server.cpp src/transform_stream.cpp src/wall_clock.cpp)
target_include_directories(igtl PUBLIC include)
target_link_libraries(igtl PUBLIC core hal camera emtracker Threads::Threads PRIVATE lapnav::openigtlink lapnav::opencv_imgproc spdlog::spdlog)
