cmake_minimum_required(VERSION 3.25)
# C as well: Debian's ITK configuration probes HDF5 with a C compiler.
project(lapnav VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(LAPNAV_WERROR "Treat warnings as errors" OFF)
option(LAPNAV_FUZZ "Build libFuzzer targets (clang only)" OFF)
option(LAPNAV_BENCH "Build Google Benchmark programs" ON)

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Wno-missing-field-initializers)
if(LAPNAV_WERROR)
  add_compile_options(-Werror)
endif()
if(LAPNAV_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "LAPNAV_FUZZ needs clang (libFuzzer)")
  endif()
  # Libraries get coverage instrumentation; only fuzz executables link the fuzzer main.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PNG REQUIRED)
# Recordings (docs/formats.md "Recordings"): zlib's CRC-32 and zstd for MCAP's chunks.
find_package(ZLIB REQUIRED)
# OpenSSL's libcrypto: SHA-256 of the files a recording names (the CT's).
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
# The operating room's controls: a USB foot switch (hidapi, its hidraw backend) and GPIO (libgpiod v1).
pkg_check_modules(HIDAPI REQUIRED IMPORTED_TARGET hidapi-hidraw)
pkg_check_modules(GPIOD REQUIRED IMPORTED_TARGET libgpiod)
# OpenCV's image modules (docs/architecture.md "Libraries"): imgproc, and imgcodecs for MJPEG. Debian's split -dev packages ship no
# CMake config, so the headers and libraries are found directly.
find_path(OPENCV_INCLUDE_DIR opencv2/imgproc.hpp PATH_SUFFIXES opencv4 REQUIRED)
find_library(OPENCV_CORE_LIB opencv_core REQUIRED)
find_library(OPENCV_IMGPROC_LIB opencv_imgproc REQUIRED)
find_library(OPENCV_IMGCODECS_LIB opencv_imgcodecs REQUIRED)
add_library(lapnav::opencv_imgproc INTERFACE IMPORTED)
target_include_directories(lapnav::opencv_imgproc SYSTEM INTERFACE ${OPENCV_INCLUDE_DIR})
target_link_libraries(lapnav::opencv_imgproc INTERFACE ${OPENCV_IMGCODECS_LIB} ${OPENCV_IMGPROC_LIB} ${OPENCV_CORE_LIB})
# calib3d for calibration, and features2d for findCirclesGrid's blob detector.
find_library(OPENCV_CALIB3D_LIB opencv_calib3d REQUIRED)
find_library(OPENCV_FEATURES2D_LIB opencv_features2d REQUIRED)
add_library(lapnav::opencv_calib3d INTERFACE IMPORTED)
target_link_libraries(lapnav::opencv_calib3d INTERFACE ${OPENCV_CALIB3D_LIB} ${OPENCV_FEATURES2D_LIB} lapnav::opencv_imgproc)
# ChArUco boards need the contrib aruco module (libopencv-contrib-dev); without it they are refused by name.
find_library(OPENCV_ARUCO_LIB opencv_aruco)
find_path(OPENCV_ARUCO_INCLUDE opencv2/aruco/charuco.hpp PATH_SUFFIXES opencv4)
if(OPENCV_ARUCO_LIB AND OPENCV_ARUCO_INCLUDE)
  add_library(lapnav::opencv_aruco INTERFACE IMPORTED)
  target_link_libraries(lapnav::opencv_aruco INTERFACE ${OPENCV_ARUCO_LIB} lapnav::opencv_calib3d)
else()
  message(STATUS "OpenCV's aruco module not found: no ChArUco boards")
endif()

# Volume files (docs/architecture.md "Libraries"): GDCM for DICOM series; each other format on its
# own library: NrrdIO and MetaIO as ITK builds them (C and plain C++: Debian's ITK 5.2 headers
# refuse clang, so ITK's ImageIO classes cannot be used), nifticlib for NIfTI.
find_package(GDCM REQUIRED)
add_library(lapnav::gdcm INTERFACE IMPORTED)
target_include_directories(lapnav::gdcm SYSTEM INTERFACE ${GDCM_INCLUDE_DIRS})
target_link_libraries(lapnav::gdcm INTERFACE gdcmMSFF)
find_package(ITK REQUIRED COMPONENTS ITKNrrdIO ITKMetaIO)
find_library(NIFTI_IO_LIB niftiio REQUIRED)
find_library(ZNZ_LIB znz REQUIRED)
find_path(NIFTI_INCLUDE_DIR nifti1_io.h PATH_SUFFIXES nifti REQUIRED)
add_library(lapnav::itk_formats INTERFACE IMPORTED)
target_include_directories(lapnav::itk_formats SYSTEM INTERFACE ${ITK_INCLUDE_DIRS})
target_link_libraries(lapnav::itk_formats INTERFACE ITKNrrdIO ITKMetaIO)
add_library(lapnav::nifti INTERFACE IMPORTED)
target_include_directories(lapnav::nifti SYSTEM INTERFACE ${NIFTI_INCLUDE_DIR})
target_link_libraries(lapnav::nifti INTERFACE ${NIFTI_IO_LIB} ${ZNZ_LIB})
find_package(nlohmann_json REQUIRED)
find_package(meshoptimizer REQUIRED)
# OpenIGTLink's reference implementation (docs/openigtlink.md): its messages, packed
# and read. Its headers are not warning-clean, so they are included as system headers.
find_path(OPENIGTLINK_INCLUDE_DIR igtlMessageBase.h PATH_SUFFIXES openigtlink REQUIRED)
find_library(OPENIGTLINK_LIB OpenIGTLink PATH_SUFFIXES openigtlink REQUIRED)
add_library(lapnav::openigtlink INTERFACE IMPORTED)
target_include_directories(lapnav::openigtlink SYSTEM INTERFACE ${OPENIGTLINK_INCLUDE_DIR})
target_link_libraries(lapnav::openigtlink INTERFACE ${OPENIGTLINK_LIB})

enable_testing()

# Layers, bottom up (docs/architecture.md "Layers").
add_subdirectory(hal)
add_subdirectory(core)
add_subdirectory(drivers/emtracker)
add_subdirectory(drivers/camera)
add_subdirectory(io)
add_subdirectory(record)
add_subdirectory(igtl)
add_subdirectory(render)
add_subdirectory(sim)
add_subdirectory(appliance)
add_subdirectory(app)
add_subdirectory(tests)
if(LAPNAV_BENCH)
  add_subdirectory(bench)
endif()
