# End-to-end tests: the real node executables on the synthetic multi-view
# world, observed over the bus and checked against the simulator's ground
# truth.
#
# panoptes_e2e_test(NAME TIMEOUT s [LIBS ...] [DEFINES ...] [DEPENDS ...]):
# a test of the ten node processes (e2e_support.hpp), run alone
# (RUN_SERIAL: ten processes share two cores), linked with the bus, the
# simulator and the evaluation, and LIBS; built after the nodes and DEPENDS.
function(panoptes_e2e_test name)
  cmake_parse_arguments(E2E "" "TIMEOUT" "LIBS;DEFINES;DEPENDS" ${ARGN})
  add_executable(${name} ${name}.cpp e2e_support.hpp)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(${name} PRIVATE panoptes_bus panoptes_sim panoptes_eval ${E2E_LIBS} GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}" ${E2E_DEFINES})
  add_dependencies(${name} camera_node tracker_node fusion_node alarm_node panoptes_site ${E2E_DEPENDS})
  panoptes_warnings(${name})
  gtest_discover_tests(${name} PROPERTIES LABELS e2e RUN_SERIAL TRUE TIMEOUT ${E2E_TIMEOUT} DISCOVERY_TIMEOUT 30)
endfunction()

panoptes_e2e_test(pipeline_test TIMEOUT 180)

add_executable(camera_delivery_test camera_delivery_test.cpp)
target_include_directories(camera_delivery_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(camera_delivery_test PRIVATE panoptes_bus opencv_videoio opencv_imgproc GTest::gtest_main)
target_compile_definitions(camera_delivery_test PRIVATE BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
add_dependencies(camera_delivery_test camera_node panoptes_site)
panoptes_warnings(camera_delivery_test)
gtest_discover_tests(camera_delivery_test PROPERTIES LABELS e2e TIMEOUT 90 DISCOVERY_TIMEOUT 30)

# Faults (issue 7): corrupted messages on every topic and a tracker killed
# and restarted (one run of the ten processes, ~40 s), a camera that stops
# (~30 s), alarm_node fed a Targets3D from the future (~11 s). Alone, like
# pipeline_test.
panoptes_e2e_test(fault_test TIMEOUT 150)

# The alarm node SIGKILLed with alarms active and started again (issue 13):
# one alarm goes on under its id, the one that ended is cleared on the bus
# and in the JSON-lines sink; ~15 s per vendor case. One node process, so it
# need not run alone.
add_executable(alarm_restart_test alarm_restart_test.cpp)
target_include_directories(alarm_restart_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(alarm_restart_test PRIVATE panoptes_bus panoptes_proto GTest::gtest_main)
target_compile_definitions(alarm_restart_test PRIVATE ALARM_NODE="$<TARGET_FILE:alarm_node>")
add_dependencies(alarm_restart_test alarm_node)
panoptes_warnings(alarm_restart_test)
gtest_discover_tests(alarm_restart_test PROPERTIES LABELS e2e TIMEOUT 90 DISCOVERY_TIMEOUT 30)

# Rolling upgrades (issue 13): the ten node processes, each node kind in a
# partition of its own, joined by a relay that reads each payload with the
# next release's schema and sends it on as that release writes it; ~45 s.
# Alone, like pipeline_test.
panoptes_e2e_test(upgrade_test TIMEOUT 180)

# The fault matrix (issue 13): the ten processes with a real mosquitto
# broker and subscriber, an HTTP webhook receiver and the JSON-lines file;
# each node kind SIGKILLed and restarted, the broker and the webhook down
# for 30 s, the outboxes' disk full (as root), and the alarm node alone
# given a burst of 1,000 alarms. About 45-70 s per case. Alone, like
# pipeline_test.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB_E2E REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(OpenSSL REQUIRED)
pkg_check_modules(MOSQUITTO_E2E REQUIRED IMPORTED_TARGET libmosquitto)
panoptes_e2e_test(fault_matrix_test TIMEOUT 180
  LIBS panoptes_alarm_sinks PkgConfig::HTTPLIB_E2E PkgConfig::MOSQUITTO_E2E OpenSSL::SSL OpenSSL::Crypto)

# The pipeline on a secured site (issue 12): the ten processes all on one
# vendor (Cyclone DDS; the Fast DDS variant is disabled, see the file),
# each with its certificate and permissions, run plain then secured in one
# test (~65 s): the standard figures both times, the latency cost printed.
# Alone, like pipeline_test.
panoptes_e2e_test(secured_pipeline_test TIMEOUT 300 DEFINES SOURCE_DIR="${PROJECT_SOURCE_DIR}" DEPENDS panoptes)
