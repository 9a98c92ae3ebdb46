# The console with the real system and real clients (issue 14): headless
# Chromium driven by Selenium (Console.Browser) and a Prometheus server
# (Console.Prometheus), both from Debian, through Debian's /usr/bin/python3
# (where python3-selenium installs). Each starts the ten nodes of the
# standard pipeline and a console on loopback; run alone (RUN_SERIAL).
# Screenshots, logs and figures land in the build folder.
set(_console_deps camera_node tracker_node fusion_node alarm_node console_node panoptes panoptes_site)
add_test(NAME Console.Browser
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/console_browser_test.py
          --bin ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} --out ${CMAKE_CURRENT_BINARY_DIR}/browser)
set_tests_properties(Console.Browser PROPERTIES LABELS "e2e;console" RUN_SERIAL TRUE TIMEOUT 240)
add_test(NAME Console.Prometheus
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/console_prometheus_test.py
          --bin ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} --out ${CMAKE_CURRENT_BINARY_DIR}/prometheus)
set_tests_properties(Console.Prometheus PROPERTIES LABELS "e2e;console" RUN_SERIAL TRUE TIMEOUT 180)

# The console_node process on a bus the test writes to (no pipeline): acks
# across consoles and vendors, a frozen then silent camera, bad requests and
# bad setups.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB_TEST REQUIRED IMPORTED_TARGET cpp-httplib)
add_executable(console_node_test console_node_test.cpp)
target_include_directories(console_node_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(console_node_test PRIVATE panoptes_bus PkgConfig::HTTPLIB_TEST GTest::gtest_main)
target_compile_definitions(console_node_test PRIVATE CONSOLE_NODE="$<TARGET_FILE:console_node>"
  TRACKER_NODE="$<TARGET_FILE:tracker_node>")
add_dependencies(console_node_test console_node tracker_node)
panoptes_warnings(console_node_test)
gtest_discover_tests(console_node_test PROPERTIES LABELS "integration;console" TIMEOUT 120 DISCOVERY_TIMEOUT 30)
