add_library(io src/serial_capture.cpp src/pose_stream.cpp src/plus_sequence.cpp src/png.cpp src/camera_file.cpp src/fiducial_file.cpp)
target_include_directories(io PUBLIC include)
target_link_libraries(io PUBLIC core core_calib PRIVATE PNG::PNG)
