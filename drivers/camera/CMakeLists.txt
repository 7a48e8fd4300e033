# Video capture (issue 4): V4L2 over the hal::VideoDevice seam. libcamera comes later.
add_library(camera src/fourcc.cpp src/v4l2_capture.cpp src/capture_supervisor.cpp src/convert.cpp)
target_include_directories(camera PUBLIC include)
target_link_libraries(camera PUBLIC hal core PRIVATE lapnav::opencv_imgproc)
