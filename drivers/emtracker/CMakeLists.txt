# The pure codecs are their own target so fuzzers and benchmarks link nothing else.
add_library(emtracker_codec src/ndi_codec.cpp src/bird_codec.cpp)
target_include_directories(emtracker_codec PUBLIC include)
target_link_libraries(emtracker_codec PUBLIC core)

add_library(emtracker
  src/serial_errors.cpp
  src/link_supervisor.cpp
  src/aurora_tracker.cpp
  src/bird_tracker.cpp)
target_link_libraries(emtracker PUBLIC emtracker_codec hal core PRIVATE spdlog::spdlog)
