# Integration tests: real DDS participants (both vendors, across vendors) on
# the built-in loopback profiles. Each test runs in its own partition.
add_executable(bus_test bus_test.cpp)
target_include_directories(bus_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(bus_test PRIVATE panoptes_bus GTest::gtest_main)
panoptes_warnings(bus_test)
gtest_discover_tests(bus_test PROPERTIES LABELS integration TIMEOUT 60 DISCOVERY_TIMEOUT 30)
