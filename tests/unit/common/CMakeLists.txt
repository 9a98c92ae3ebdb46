# common/ unit tests: config, flags, time (no DDS).
add_executable(common_unit_tests config_test.cpp flags_test.cpp)
target_link_libraries(common_unit_tests PRIVATE panoptes_config panoptes_node GTest::gtest_main)
panoptes_warnings(common_unit_tests)
gtest_discover_tests(common_unit_tests PROPERTIES LABELS unit)
