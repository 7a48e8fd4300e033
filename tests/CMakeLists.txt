find_package(GTest REQUIRED)
include(GoogleTest)

# Real data sets live beside the checkout (../shared/data); tests that need one skip
# with a message when it is absent.
get_filename_component(LAPNAV_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)

# Tests that start no thread of their own (a census: each run under `strace -f -e clone`, none
# cloned a thread). ThreadSanitizer can find nothing in them, so the tsan preset, which sets
# LAPNAV_THREADED_TESTS_ONLY, neither builds nor runs them; every other build runs them all. A
# new test is threaded until it is put here.
set(LAPNAV_SINGLE_THREADED_TESTS
    test_bird_codec test_camera_file test_clock_alignment test_mcap test_csv_reader test_digitisation test_faults
    test_fixed_lag_smoother test_geometry test_hal test_hand_eye test_hand_eye_images test_label_surface
    test_liver_phantom test_marker_detection test_measurement_noise test_ndi_codec test_overlay_error test_pivot_calibration
    test_point_registration test_poll_schedule test_pose_filter test_pose_history test_pose_stream test_realtime
    test_recorded_streams test_serial_capture test_sim_capture_card test_temporal_calibration test_tool_tracking
    test_tracking_recordings test_v4l2_capture test_view_guide)
option(LAPNAV_THREADED_TESTS_ONLY "build and run only the tests that start threads (for ThreadSanitizer)" OFF)

function(lapnav_unit_test name)
  if(LAPNAV_THREADED_TESTS_ONLY AND name IN_LIST LAPNAV_SINGLE_THREADED_TESTS)
    add_executable(${name} EXCLUDE_FROM_ALL unit/${name}.cpp ${ARGN})
    target_link_libraries(${name} PRIVATE GTest::gtest GTest::gtest_main)
    return()
  endif()
  add_executable(${name} unit/${name}.cpp ${ARGN})
  target_link_libraries(${name} PRIVATE GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE LAPNAV_SHARED_DATA="${LAPNAV_SHARED_DATA}"
                                             LAPNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120)
endfunction()

lapnav_unit_test(test_geometry)
target_link_libraries(test_geometry PRIVATE core)
lapnav_unit_test(test_pose_filter)
target_link_libraries(test_pose_filter PRIVATE core sim)
lapnav_unit_test(test_measurement_noise)
target_link_libraries(test_measurement_noise PRIVATE core sim)
add_executable(test_pose_filter_endurance unit/test_pose_filter_endurance.cpp)
target_link_libraries(test_pose_filter_endurance PRIVATE core GTest::gtest GTest::gtest_main)
if(LAPNAV_THREADED_TESTS_ONLY)  # single-threaded, as those above
  set_target_properties(test_pose_filter_endurance PROPERTIES EXCLUDE_FROM_ALL TRUE)
else()
  add_test(NAME pose_filter_endurance COMMAND test_pose_filter_endurance)
endif()
# Half a million updates here; scripts/soak runs ten million.
if(TEST pose_filter_endurance)
  set_tests_properties(pose_filter_endurance PROPERTIES TIMEOUT 300)
endif()
lapnav_unit_test(test_pose_history)
target_link_libraries(test_pose_history PRIVATE core sim)
lapnav_unit_test(test_tool_tracking)
target_link_libraries(test_tool_tracking PRIVATE core)
lapnav_unit_test(test_run_loop)
target_link_libraries(test_run_loop PRIVATE appliance)
lapnav_unit_test(test_fixed_lag_smoother)
target_link_libraries(test_fixed_lag_smoother PRIVATE core sim)
lapnav_unit_test(test_pipeline)
target_link_libraries(test_pipeline PRIVATE core)
lapnav_unit_test(test_clock_alignment)
target_link_libraries(test_clock_alignment PRIVATE core sim)
lapnav_unit_test(test_lockstep_clock)
target_link_libraries(test_lockstep_clock PRIVATE hal sim)
lapnav_unit_test(test_tracking_recordings)
target_link_libraries(test_tracking_recordings PRIVATE core io)
lapnav_unit_test(test_sim_capture_card)
target_link_libraries(test_sim_capture_card PRIVATE sim)
lapnav_unit_test(test_serial_replay)
target_link_libraries(test_serial_replay PRIVATE sim)
lapnav_unit_test(test_v4l2_capture)
target_link_libraries(test_v4l2_capture PRIVATE camera sim)
lapnav_unit_test(test_frame_conversion)
target_link_libraries(test_frame_conversion PRIVATE camera sim io)
if(TARGET camera_libcamera)  # built only where libcamera is found
  lapnav_unit_test(test_libcamera_mapping)
  target_link_libraries(test_libcamera_mapping PRIVATE camera_libcamera)
endif()
# OpenCV's corner finder is the independent judge of the rendered target.
lapnav_unit_test(test_pivot_calibration)
target_link_libraries(test_pivot_calibration PRIVATE core)
lapnav_unit_test(test_temporal_calibration)
target_link_libraries(test_temporal_calibration PRIVATE core sim)
lapnav_unit_test(test_undistortion)
target_link_libraries(test_undistortion PRIVATE core sim lapnav::opencv_calib3d)
lapnav_unit_test(test_hand_eye)
target_link_libraries(test_hand_eye PRIVATE core_calib sim)  # OpenCV's five methods are the baseline
lapnav_unit_test(test_camera_file)
target_link_libraries(test_camera_file PRIVATE io)
lapnav_unit_test(test_camera_calibration)
target_link_libraries(test_camera_calibration PRIVATE core_calib sim)
lapnav_unit_test(test_point_registration)
target_link_libraries(test_point_registration PRIVATE core)
lapnav_unit_test(test_digitisation)
target_link_libraries(test_digitisation PRIVATE core)
lapnav_unit_test(test_volume)
target_link_libraries(test_volume PRIVATE core)
lapnav_unit_test(test_liver_phantom)
target_link_libraries(test_liver_phantom PRIVATE sim core_mesh)
lapnav_unit_test(test_label_surface)
target_link_libraries(test_label_surface PRIVATE core_mesh)
lapnav_unit_test(test_marker_detection)
target_link_libraries(test_marker_detection PRIVATE core)
lapnav_unit_test(test_render_basics)
target_link_libraries(test_render_basics PRIVATE render lapnav::opencv_calib3d)
lapnav_unit_test(test_volume_layer)
target_link_libraries(test_volume_layer PRIVATE render)
lapnav_unit_test(test_label_layer)
target_link_libraries(test_label_layer PRIVATE render)
lapnav_unit_test(test_scene)
target_link_libraries(test_scene PRIVATE render sim io)
lapnav_unit_test(test_hud_layer)
target_link_libraries(test_hud_layer PRIVATE render PkgConfig::FREETYPE)
lapnav_unit_test(test_window_context)
target_link_libraries(test_window_context PRIVATE render PkgConfig::X11)
lapnav_unit_test(test_world)
target_link_libraries(test_world PRIVATE sim emtracker hal)
lapnav_unit_test(test_scene_camera)
target_link_libraries(test_scene_camera PRIVATE sim camera)
# Frames that must allocate nothing: their binaries count operator new (unit/counted_new.hpp),
# exported for the libraries GL loads.
foreach(t test_hud_layer test_scene test_scene_camera)
  target_sources(${t} PRIVATE unit/counted_new.cpp)
  set_target_properties(${t} PROPERTIES ENABLE_EXPORTS ON)
endforeach()
lapnav_unit_test(test_video_layer)
target_link_libraries(test_video_layer PRIVATE render sim camera lapnav::opencv_imgproc)
lapnav_unit_test(test_volume_files)
target_link_libraries(test_volume_files PRIVATE io sim lapnav::gdcm)
lapnav_unit_test(test_overlay_error)
target_link_libraries(test_overlay_error PRIVATE core)
lapnav_unit_test(test_hand_eye_images)
target_link_libraries(test_hand_eye_images PRIVATE core_calib sim)
lapnav_unit_test(test_view_guide)
target_link_libraries(test_view_guide PRIVATE core_calib sim)
lapnav_unit_test(test_fisheye)
target_link_libraries(test_fisheye PRIVATE core_calib sim)
if(TARGET lapnav::opencv_aruco)
  lapnav_unit_test(test_charuco)
  target_link_libraries(test_charuco PRIVATE core_calib sim)
endif()
lapnav_unit_test(test_calibration_target)
target_link_libraries(test_calibration_target PRIVATE camera sim lapnav::opencv_calib3d)
lapnav_unit_test(test_ndi_codec)
target_link_libraries(test_ndi_codec PRIVATE emtracker_codec)
lapnav_unit_test(test_bird_codec)
target_link_libraries(test_bird_codec PRIVATE emtracker_codec)
lapnav_unit_test(test_recorded_streams)
target_link_libraries(test_recorded_streams PRIVATE emtracker_codec io)
lapnav_unit_test(test_poll_schedule)
target_link_libraries(test_poll_schedule PRIVATE emtracker)
lapnav_unit_test(test_aurora_session)
target_link_libraries(test_aurora_session PRIVATE emtracker sim)
lapnav_unit_test(test_bird_session)
target_link_libraries(test_bird_session PRIVATE emtracker sim)
lapnav_unit_test(test_hal)
target_link_libraries(test_hal PRIVATE hal)
lapnav_unit_test(test_realtime)
target_link_libraries(test_realtime PRIVATE hal)

lapnav_unit_test(test_capture_replay)
target_link_libraries(test_capture_replay PRIVATE emtracker sim)
lapnav_unit_test(test_no_heap_per_sample)
target_link_libraries(test_no_heap_per_sample PRIVATE emtracker sim)
lapnav_unit_test(test_faults)
target_link_libraries(test_faults PRIVATE sim)
lapnav_unit_test(test_pose_stream)
target_link_libraries(test_pose_stream PRIVATE io)
lapnav_unit_test(test_csv_reader)
target_link_libraries(test_csv_reader PRIVATE io)
lapnav_unit_test(test_serial_capture)
target_link_libraries(test_serial_capture PRIVATE io)

# The loop's threads (tracker, camera, controls, render, frame log, recorder) under the sanitizers: a
# short run of the README's scene with the foot switch scripted, recorded, then replayed (the replay's
# line and frame threads), in the ci preset under ASan+UBSan and in scripts/test's second pass under
# TSan. Its check is theirs (halt on the first report); what the runs compute is checked by
# tests/hil/test_run_lockstep_cli.py, test_run_scene_cli.py and test_replay_cli.py.
set(sanitized_dir ${CMAKE_CURRENT_BINARY_DIR}/run_loop_sanitized)
add_test(NAME run_loop_sanitized_clean COMMAND ${CMAKE_COMMAND} -E rm -rf ${sanitized_dir})
add_test(NAME run_loop_sanitized COMMAND lapnav run --scene ${CMAKE_CURRENT_SOURCE_DIR}/scenes/sanitized-run.yaml --frames 40
         --out ${sanitized_dir}/out --record ${sanitized_dir}/rec)
add_test(NAME run_replay_sanitized COMMAND lapnav run --scene ${CMAKE_CURRENT_SOURCE_DIR}/scenes/sanitized-run.yaml
         --replay ${sanitized_dir}/rec --fast --out ${sanitized_dir}/replayed)
set_tests_properties(run_loop_sanitized_clean PROPERTIES FIXTURES_SETUP sanitized_clean)
set_tests_properties(run_loop_sanitized PROPERTIES TIMEOUT 300 FIXTURES_REQUIRED sanitized_clean
                     FIXTURES_SETUP sanitized_recording)
set_tests_properties(run_replay_sanitized PROPERTIES TIMEOUT 300 FIXTURES_REQUIRED sanitized_recording)

# tests/hil: the Python emulators against the lapnav executable (Debian's python3 has
# pyserial and pytest; the python3 first on PATH may not).
# One ctest entry per file, so each has its own time limit and they run in parallel.
file(GLOB hil_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/hil/test_*.py)
foreach(hil_file ${hil_files})
  get_filename_component(hil_name ${hil_file} NAME_WE)
  add_test(NAME hil_${hil_name}
    COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${hil_file})
  set_tests_properties(hil_${hil_name} PROPERTIES ENVIRONMENT "LAPNAV_BIN=$<TARGET_FILE:lapnav>" TIMEOUT 900 LABELS hil)
  # test_run_cli.py's rigs drive lapnav run from another process and time it on the wall clock,
  # as test_record_wall_clock_cli.py times the recorder: alone on the machine, so that another
  # test's load does not slow what they time (the simulated scene's timing is checked on the
  # lockstep clock, in test_run_lockstep_cli.py). The soak too: a unit starved of the cores falls
  # behind and catches up, which reads as memory growth, and it checks the steady state.
  if(hil_name MATCHES "^test_(run_cli|record_wall_clock_cli|soak)$")
    set_tests_properties(hil_${hil_name} PROPERTIES RUN_SERIAL TRUE)
  endif()
endforeach()

# bench/reports.py, which writes docs/performance.md's and docs/accuracy.md's tables.
add_test(NAME bench_reports COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider
         ${CMAKE_CURRENT_SOURCE_DIR}/tools/test_bench_reports.py)

# Short fuzz runs of every parser (clang's libFuzzer; the ci preset builds them).
if(LAPNAV_FUZZ)
  foreach(target fuzz_ndi_reply fuzz_bird_record fuzz_text_inputs fuzz_pose_filter fuzz_volume_files fuzz_mcap_reader
                 fuzz_igtl_requests fuzz_igtl_stream)
    add_executable(${target} fuzz/${target}.cpp)
    target_link_libraries(${target} PRIVATE emtracker_codec sim io record igtl)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
    # Inputs go to a folder in the build (a target may seed it itself, as fuzz_volume_files does).
    file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/${target}_corpus)
    set(fuzz_options -rss_limit_mb=1024)
    if(target STREQUAL fuzz_volume_files)
      # GDCM allocates a corrupt element's claimed length (up to 4 GiB) before it finds the
      # file shorter, and lapnav then refuses the file, so this fuzzer may use that much.
      set(fuzz_options -rss_limit_mb=6144 -malloc_limit_mb=4200)
    elseif(target MATCHES "^fuzz_igtl_")
      list(APPEND fuzz_options -dict=${CMAKE_CURRENT_SOURCE_DIR}/fuzz/igtl.dict)  # the header's words
    endif()
    # -timeout: an input that hangs is reported, with the input, instead of stopping ctest's clock.
    add_test(NAME ${target} COMMAND ${target} -max_total_time=20 -timeout=20 ${fuzz_options} ${CMAKE_CURRENT_BINARY_DIR}/${target}_corpus)
    set_tests_properties(${target} PROPERTIES TIMEOUT 120)
  endforeach()
  # NrrdIO and MetaIO leak a little (airArray, MetaImage::ReadStream) on some corrupt headers,
  # inside the libraries, which would fail the run: leaks are checked by the unit tests instead.
  set_tests_properties(fuzz_volume_files PROPERTIES ENVIRONMENT_MODIFICATION "ASAN_OPTIONS=string_append::detect_leaks=0")
endif()
lapnav_unit_test(test_mcap)
target_link_libraries(test_mcap PRIVATE io)
lapnav_unit_test(test_session_recorder)
target_link_libraries(test_session_recorder PRIVATE record)
lapnav_unit_test(test_plus_export)
target_link_libraries(test_plus_export PRIVATE appliance ITKMetaIO ITKNrrdIO)
target_include_directories(test_plus_export SYSTEM PRIVATE ${ITK_INCLUDE_DIRS})
lapnav_unit_test(test_igtl_server)
target_link_libraries(test_igtl_server PRIVATE igtl lapnav::openigtlink lapnav::opencv_calib3d)  # cv::undistort, the judge

# OpenIGTLink's reference example programs (Debian's openigtlink-examples), built from their
# sources as they ship, are the independent peers of tests/hil/test_igtl_cli.py.
set(IGTL_EXAMPLES /usr/share/doc/openigtlink-examples/examples)
if(NOT EXISTS ${IGTL_EXAMPLES}/Receiver/ReceiveClient.cxx)
  message(FATAL_ERROR "OpenIGTLink's example programs are missing: scripts/setup-debian installs openigtlink-examples")
endif()
foreach(example Receiver/ReceiveClient Tracker/TrackerServer)
  get_filename_component(example_name ${example} NAME)
  add_executable(igtl_${example_name} ${IGTL_EXAMPLES}/${example}.cxx)
  target_link_libraries(igtl_${example_name} PRIVATE lapnav::openigtlink)
  target_compile_options(igtl_${example_name} PRIVATE -w)  # their code, as it ships
endforeach()
lapnav_unit_test(test_igtl_feed)
target_link_libraries(test_igtl_feed PRIVATE appliance lapnav::openigtlink)
lapnav_unit_test(test_igtl_tracker)
target_link_libraries(test_igtl_tracker PRIVATE igtl lapnav::openigtlink)
