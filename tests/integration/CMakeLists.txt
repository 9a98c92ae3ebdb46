# Integration tests: real DDS participants (both vendors, across vendors) on
# the built-in loopback profiles. Each test runs in its own partition.
add_executable(bus_test bus_test.cpp)
target_include_directories(bus_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(bus_test PRIVATE panoptes_bus GTest::gtest_main)
panoptes_warnings(bus_test)
gtest_discover_tests(bus_test PROPERTIES LABELS integration TIMEOUT 60 DISCOVERY_TIMEOUT 30)

# Per-camera frame channels (DDS partitions): filtering, "all", isolation.
add_executable(channels_test channels_test.cpp)
target_include_directories(channels_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(channels_test PRIVATE panoptes_bus GTest::gtest_main)
panoptes_warnings(channels_test)
gtest_discover_tests(channels_test PROPERTIES LABELS integration TIMEOUT 60 DISCOVERY_TIMEOUT 30)

# DDS-Security (issue 12): a site provisioned by deploy/security/provision.sh,
# the four vendor pairs secured, rogue participants without a certificate
# and with another role's.
add_executable(panoptes_test_peer ${PROJECT_SOURCE_DIR}/tests/support/secure_peer.cpp)
target_link_libraries(panoptes_test_peer PRIVATE panoptes_bus)
panoptes_warnings(panoptes_test_peer)
add_executable(security_test security_test.cpp)
target_include_directories(security_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(security_test PRIVATE panoptes_bus GTest::gtest_main)
target_compile_definitions(security_test PRIVATE BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
  SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(security_test panoptes panoptes_site panoptes_test_peer camera_node tracker_node)
panoptes_warnings(security_test)
gtest_discover_tests(security_test PROPERTIES LABELS integration TIMEOUT 90 DISCOVERY_TIMEOUT 30)

add_executable(node_process_test node_process_test.cpp)
target_include_directories(node_process_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(node_process_test PRIVATE panoptes_bus GTest::gtest_main)
target_compile_definitions(node_process_test PRIVATE
  CAMERA_NODE="$<TARGET_FILE:camera_node>" TRACKER_NODE="$<TARGET_FILE:tracker_node>"
  FUSION_NODE="$<TARGET_FILE:fusion_node>" ALARM_NODE="$<TARGET_FILE:alarm_node>"
  STANDARD_SCENARIO="${PROJECT_SOURCE_DIR}/deploy/scenarios/standard.pbtxt")
add_dependencies(node_process_test camera_node tracker_node fusion_node alarm_node)
panoptes_warnings(node_process_test)
gtest_discover_tests(node_process_test PROPERTIES LABELS integration TIMEOUT 60 DISCOVERY_TIMEOUT 30)

# The network rule: nodes of both vendors in a namespace whose only exit is a
# counted trap; nothing may be sent into it. Needs root (skipped otherwise).
add_test(NAME NetworkRule.NothingLeavesLoopback
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/network_trap_test.sh ${PROJECT_BINARY_DIR}/bin 5
          ${PROJECT_SOURCE_DIR}/deploy/scenarios/standard.pbtxt)
set_tests_properties(NetworkRule.NothingLeavesLoopback PROPERTIES
  LABELS integration SKIP_RETURN_CODE 77 TIMEOUT 60)

# alarm_node as a process: a late joiner gets the active alarm (with its
# snapshot) and its clear; the node on one vendor, the rest on the other.
add_executable(alarm_node_test alarm_node_test.cpp)
target_include_directories(alarm_node_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(alarm_node_test PRIVATE panoptes_bus panoptes_geometry opencv_imgcodecs opencv_calib3d
  GTest::gtest_main)
target_compile_definitions(alarm_node_test PRIVATE ALARM_NODE="$<TARGET_FILE:alarm_node>")
add_dependencies(alarm_node_test alarm_node)
panoptes_warnings(alarm_node_test)
gtest_discover_tests(alarm_node_test PROPERTIES LABELS integration TIMEOUT 90 DISCOVERY_TIMEOUT 30)

# The frames refusals of each node that takes frames (tracker, alarm,
# console), as processes on real DDS: ~5 s each.
add_executable(frame_ingest_test frame_ingest_test.cpp)
target_include_directories(frame_ingest_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
pkg_check_modules(HTTPLIB_INGEST REQUIRED IMPORTED_TARGET cpp-httplib)
target_link_libraries(frame_ingest_test PRIVATE panoptes_bus PkgConfig::HTTPLIB_INGEST GTest::gtest_main)
target_compile_definitions(frame_ingest_test PRIVATE BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
add_dependencies(frame_ingest_test tracker_node alarm_node console_node)
panoptes_warnings(frame_ingest_test)
gtest_discover_tests(frame_ingest_test PROPERTIES LABELS integration TIMEOUT 60 DISCOVERY_TIMEOUT 30)
