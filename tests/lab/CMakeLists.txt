# Several hosts: network-namespace lab (deploy/lab.sh). Each test runs the
# lab (four hosts as namespaces on a bridge, the ten nodes spread over them)
# and checks what it recorded. Needs root for `ip netns`; CI runs as root.
# Run alone (RUN_SERIAL): ten processes share two cores, and the lab's
# namespace names are fixed.
add_executable(lab_test lab_test.cpp)
target_include_directories(lab_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(lab_test PRIVATE panoptes_sim panoptes_proto panoptes_util GTest::gtest_main)
target_compile_definitions(lab_test PRIVATE LAB_SCRIPT="${PROJECT_SOURCE_DIR}/deploy/lab.sh"
                                            BUILD_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(lab_test camera_node tracker_node fusion_node alarm_node panoptes panoptes_site)
panoptes_warnings(lab_test)
gtest_discover_tests(lab_test PROPERTIES LABELS e2e RUN_SERIAL TRUE TIMEOUT 150 DISCOVERY_TIMEOUT 30)
