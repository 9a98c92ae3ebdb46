# fusion tests: the fusion core in memory (suites Fusion*, Calib*)
add_executable(fusion_unit_tests
  appearance_test.cpp
  fusion_test.cpp
  step_clock_test.cpp
  triangulation_test.cpp)
target_link_libraries(fusion_unit_tests PRIVATE panoptes_fusion opencv_calib3d opencv_imgproc opencv_imgcodecs
  GTest::gtest_main)
target_include_directories(fusion_unit_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests)
panoptes_warnings(fusion_unit_tests)
gtest_discover_tests(fusion_unit_tests PROPERTIES LABELS unit)
