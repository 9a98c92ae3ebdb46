# sim and sources tests (suites Sim*, Sources*)
add_executable(sim_world_test sim_world_test.cpp)
target_link_libraries(sim_world_test PRIVATE panoptes_sim panoptes_sim_dataset opencv_calib3d opencv_imgproc opencv_videoio
  GTest::gtest_main)
target_compile_definitions(sim_world_test PRIVATE
  PANOPTES_STANDARD_SCENARIO="${PROJECT_SOURCE_DIR}/deploy/scenarios/standard.pbtxt")
panoptes_warnings(sim_world_test)
gtest_discover_tests(sim_world_test PROPERTIES LABELS unit)

add_executable(sources_test sources_test.cpp)
target_link_libraries(sources_test PRIVATE panoptes_sources panoptes_sim opencv_imgcodecs opencv_imgproc
  opencv_videoio GTest::gtest_main)
panoptes_warnings(sources_test)
gtest_discover_tests(sources_test PROPERTIES LABELS unit)
