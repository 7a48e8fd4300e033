# OpenIGTLink (docs/openigtlink.md): the unit's server for 3D Slicer, PLUS and their
# peers, its messages packed and read by the protocol's reference implementation.
add_library(igtl src/messages.cpp src/request_reader.cpp src/server.cpp src/wall_clock.cpp)
target_include_directories(igtl PUBLIC include)
target_link_libraries(igtl PUBLIC core hal camera Threads::Threads PRIVATE lapnav::openigtlink spdlog::spdlog)
