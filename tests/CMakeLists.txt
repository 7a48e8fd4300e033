find_package(GTest REQUIRED)
include(GoogleTest)

# Real data sets live beside the checkout (../shared/data); tests that need one skip
# with a message when it is absent.
get_filename_component(LAPNAV_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)

function(lapnav_unit_test name)
  add_executable(${name} unit/${name}.cpp ${ARGN})
  target_link_libraries(${name} PRIVATE GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE LAPNAV_SHARED_DATA="${LAPNAV_SHARED_DATA}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120)
endfunction()

lapnav_unit_test(test_ndi_codec)
target_link_libraries(test_ndi_codec PRIVATE emtracker_codec)
lapnav_unit_test(test_bird_codec)
target_link_libraries(test_bird_codec PRIVATE emtracker_codec)
lapnav_unit_test(test_recorded_streams)
target_link_libraries(test_recorded_streams PRIVATE emtracker_codec io)
lapnav_unit_test(test_aurora_session)
target_link_libraries(test_aurora_session PRIVATE emtracker sim)
lapnav_unit_test(test_bird_session)
target_link_libraries(test_bird_session PRIVATE emtracker sim)
