# The README's demo (deploy/run-local.sh) and its outputs: the real script
# and node processes; Ctrl-C, video-file sites, the mosaic, map and summary.
# Run alone (RUN_SERIAL): ten processes share two cores. The Ctrl-C test
# takes 55-75 s, and 100 s on a machine at load 14 (TIMEOUT 240); the
# secured run ~55 s.
add_executable(demo_test demo_test.cpp)
target_include_directories(demo_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(demo_test PRIVATE panoptes_bus panoptes_proto panoptes_recording opencv_videoio GTest::gtest_main)
target_compile_definitions(demo_test PRIVATE
  BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}" BUILD_DIR="${PROJECT_BINARY_DIR}" SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(demo_test camera_node tracker_node fusion_node alarm_node panoptes panoptes_site panoptes_report
  panoptes_dataset)
panoptes_warnings(demo_test)
gtest_discover_tests(demo_test PROPERTIES LABELS e2e RUN_SERIAL TRUE TIMEOUT 240 DISCOVERY_TIMEOUT 30)
