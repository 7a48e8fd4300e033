find_package(benchmark REQUIRED)
add_executable(bench_emtracker_codecs bench_emtracker_codecs.cpp)
target_link_libraries(bench_emtracker_codecs PRIVATE emtracker_codec benchmark::benchmark)
add_executable(bench_tracker_latency bench_tracker_latency.cpp)
target_link_libraries(bench_tracker_latency PRIVATE emtracker sim spdlog::spdlog)

# The OpenCV baseline for the pose filter needs opencv_video (libopencv-video-dev, which
# `scripts/setup-debian --bench` installs); without it that one benchmark is left out.
find_library(OPENCV_VIDEO_LIB opencv_video)
if(OPENCV_VIDEO_LIB)
  add_executable(bench_pose_filter bench_pose_filter.cpp)
  target_link_libraries(bench_pose_filter PRIVATE core sim benchmark::benchmark ${OPENCV_VIDEO_LIB} lapnav::opencv_imgproc)
else()
  message(STATUS "bench_pose_filter left out: no opencv_video (scripts/setup-debian --bench installs it)")
endif()
add_executable(bench_filter_lag bench_filter_lag.cpp)
target_link_libraries(bench_filter_lag PRIVATE core sim)
add_executable(bench_capture bench_capture.cpp)
target_link_libraries(bench_capture PRIVATE camera sim benchmark::benchmark)
