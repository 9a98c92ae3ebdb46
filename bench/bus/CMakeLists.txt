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
  # A threshold against ddsperf in the same run (--max-ratio 8): each
  # figure of the issue's targets, all Cyclone->Cyclone (p50 latency of
  # 100 B and 921,600 B, raw and typed; 100 KiB flood), is measured and
  # within 8x of ddsperf's. The targets themselves (1.25x, 1.5x, 0.8x) are
  # no ctest check: a shared machine misses them by chance. Measured at
  # load 5-9 on 2 cores: 1 s a figure, latency 0.68-2.43x, flood 0.79-1.04x
  # (4 runs); --brief (0.4 s) gave up to 3.54x and left the typed 921,600 B
  # latency unmeasured once (its warm-up took the whole 0.4 s), so ctest
  # runs 1 s a figure on the one pair (33 s; every pair briefly took 48 s;
  # tests/integration/bus_test covers every pair). 8x leaves that noise
  # room and still fails a delay in the path (1 ms more on a 100 B round
  # trip is ~60x ddsperf's) or a figure that cannot be measured.
  add_test(NAME Bench.Bus COMMAND bench_bus --pairs cc --seconds 1 --domain 78 --max-ratio 8)
  set_tests_properties(Bench.Bus PROPERTIES LABELS bench TIMEOUT 90)
endif()
