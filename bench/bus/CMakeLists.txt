# bus benchmark
#   bench_bus  ping-pong latency and flood throughput for each vendor pair,
#              beside Cyclone DDS's ddsperf (cyclonedds-tools) in the same run
add_executable(bench_bus bench_bus.cpp child_process.cpp ddsperf.cpp)
target_link_libraries(bench_bus PRIVATE panoptes_bus panoptes_proto panoptes_util spdlog::spdlog)
# ddsperf gets the project's loopback profile: nothing may leave this host.
target_compile_definitions(bench_bus PRIVATE
  PANOPTES_CYCLONEDDS_LOOPBACK_XML="${PROJECT_SOURCE_DIR}/deploy/dds/cyclonedds-loopback.xml")
panoptes_warnings(bench_bus)
if(BUILD_TESTING)
  # Domain 78: a full run by hand (default domain 77) cannot disturb it.
  add_test(NAME Bench.Bus COMMAND bench_bus --brief --domain 78)
  set_tests_properties(Bench.Bus PROPERTIES LABELS bench TIMEOUT 90)
endif()
