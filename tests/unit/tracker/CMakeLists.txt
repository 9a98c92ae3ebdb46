# tracker tests (suites Tracker*)
add_executable(panoptes_tracker_tests
  blob_filter_test.cpp
  config_test.cpp
  learning_rate_test.cpp
  template_match_test.cpp
  tracker_test.cpp)
target_include_directories(panoptes_tracker_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(panoptes_tracker_tests PRIVATE panoptes_tracker panoptes_eval opencv_imgproc GTest::gtest_main)
panoptes_warnings(panoptes_tracker_tests)
gtest_discover_tests(panoptes_tracker_tests PROPERTIES LABELS unit)

# On the simulator's standard scenario, when the simulator is built.
if(TARGET panoptes_sim)
  add_executable(panoptes_tracker_sim_tests sim_regression_test.cpp)
  target_link_libraries(panoptes_tracker_sim_tests PRIVATE panoptes_tracker panoptes_sim panoptes_eval GTest::gtest_main)
  panoptes_warnings(panoptes_tracker_sim_tests)
  gtest_discover_tests(panoptes_tracker_sim_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
endif()
