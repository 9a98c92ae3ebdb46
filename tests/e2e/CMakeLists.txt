# End-to-end tests: the real node executables on the synthetic multi-view
# world, observed over the bus and checked against the simulator's ground
# truth. Run alone (RUN_SERIAL): ten processes share two cores.
add_executable(pipeline_test pipeline_test.cpp)
target_include_directories(pipeline_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(pipeline_test PRIVATE panoptes_bus panoptes_sim GTest::gtest_main)
target_compile_definitions(pipeline_test PRIVATE BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
add_dependencies(pipeline_test camera_node tracker_node fusion_node alarm_node panoptes_site)
panoptes_warnings(pipeline_test)
gtest_discover_tests(pipeline_test PROPERTIES LABELS e2e RUN_SERIAL TRUE TIMEOUT 180 DISCOVERY_TIMEOUT 30)

add_executable(camera_delivery_test camera_delivery_test.cpp)
target_include_directories(camera_delivery_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(camera_delivery_test PRIVATE panoptes_bus opencv_videoio opencv_imgproc GTest::gtest_main)
target_compile_definitions(camera_delivery_test PRIVATE BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
add_dependencies(camera_delivery_test camera_node panoptes_site)
panoptes_warnings(camera_delivery_test)
gtest_discover_tests(camera_delivery_test PROPERTIES LABELS e2e TIMEOUT 90 DISCOVERY_TIMEOUT 30)
