# bus benchmark
#   bench_bus  ping-pong latency and flood throughput for each vendor pair,
#              beside Cyclone DDS's ddsperf (cyclonedds-tools) in the same run
#   bench_bus_ddsperf  running ddsperf and reading its output; child processes
add_library(bench_bus_ddsperf STATIC ddsperf.cpp child_process.cpp)
target_include_directories(bench_bus_ddsperf PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_features(bench_bus_ddsperf PUBLIC cxx_std_20)
panoptes_warnings(bench_bus_ddsperf)

add_executable(bench_bus bench_bus.cpp)
target_link_libraries(bench_bus PRIVATE bench_bus_ddsperf panoptes_bus panoptes_proto panoptes_util spdlog::spdlog)
# ddsperf gets the project's loopback profile: nothing may leave this host.
target_compile_definitions(bench_bus PRIVATE
  PANOPTES_CYCLONEDDS_LOOPBACK_XML="${PROJECT_SOURCE_DIR}/deploy/dds/cyclonedds-loopback.xml")
panoptes_warnings(bench_bus)

if(BUILD_TESTING)
  add_executable(bench_bus_ddsperf_test ddsperf_parse_test.cpp)
  target_link_libraries(bench_bus_ddsperf_test PRIVATE bench_bus_ddsperf GTest::gtest_main)
  panoptes_warnings(bench_bus_ddsperf_test)
  gtest_discover_tests(bench_bus_ddsperf_test PROPERTIES LABELS unit)
  # Domain 78: a full run by hand (default domain 77) cannot disturb it.
  add_test(NAME Bench.Bus COMMAND bench_bus --brief --domain 78)
  set_tests_properties(Bench.Bus PROPERTIES LABELS bench TIMEOUT 90)
endif()
