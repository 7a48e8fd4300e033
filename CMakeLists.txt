cmake_minimum_required(VERSION 3.25)
project(lapnav VERSION 0.1.0 LANGUAGES CXX)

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
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
# OpenCV's math modules (DESIGN.md "Chosen libraries"). Debian's split -dev packages ship no
# CMake config, so the headers and libraries are found directly.
find_path(OPENCV_INCLUDE_DIR opencv2/imgproc.hpp PATH_SUFFIXES opencv4 REQUIRED)
find_library(OPENCV_CORE_LIB opencv_core REQUIRED)
find_library(OPENCV_IMGPROC_LIB opencv_imgproc REQUIRED)
add_library(lapnav::opencv_imgproc INTERFACE IMPORTED)
target_include_directories(lapnav::opencv_imgproc SYSTEM INTERFACE ${OPENCV_INCLUDE_DIR})
target_link_libraries(lapnav::opencv_imgproc INTERFACE ${OPENCV_IMGPROC_LIB} ${OPENCV_CORE_LIB})

enable_testing()

# Layers, bottom up (DESIGN.md "Layers"). render/ arrives with its issue.
add_subdirectory(hal)
add_subdirectory(core)
add_subdirectory(drivers/emtracker)
add_subdirectory(drivers/camera)
add_subdirectory(io)
add_subdirectory(sim)
add_subdirectory(app)
add_subdirectory(tests)
if(LAPNAV_BENCH)
  add_subdirectory(bench)
endif()
