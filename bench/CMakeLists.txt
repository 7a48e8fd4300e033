find_package(benchmark REQUIRED)
add_executable(bench_emtracker_codecs bench_emtracker_codecs.cpp)
target_link_libraries(bench_emtracker_codecs PRIVATE emtracker_codec benchmark::benchmark)
add_executable(bench_tracker_latency bench_tracker_latency.cpp)
target_link_libraries(bench_tracker_latency PRIVATE emtracker sim spdlog::spdlog)

# The OpenCV baseline for the pose filter: Debian's libopencv-video-dev, which
# `scripts/setup-debian --bench` installs (the split packages ship no CMake config, so the
# library and header are found directly). Without it that one benchmark is left out.
find_path(OPENCV_INCLUDE_DIR opencv2/video/tracking.hpp PATH_SUFFIXES opencv4)
find_library(OPENCV_CORE_LIB opencv_core)
find_library(OPENCV_VIDEO_LIB opencv_video)
if(OPENCV_INCLUDE_DIR AND OPENCV_CORE_LIB AND OPENCV_VIDEO_LIB)
  add_executable(bench_pose_filter bench_pose_filter.cpp)
  target_include_directories(bench_pose_filter SYSTEM PRIVATE ${OPENCV_INCLUDE_DIR})
  target_link_libraries(bench_pose_filter PRIVATE core sim benchmark::benchmark ${OPENCV_VIDEO_LIB} ${OPENCV_CORE_LIB})
else()
  message(STATUS "bench_pose_filter left out: no OpenCV (scripts/setup-debian --bench installs it)")
endif()
add_executable(bench_filter_lag bench_filter_lag.cpp)
target_link_libraries(bench_filter_lag PRIVATE core sim)
