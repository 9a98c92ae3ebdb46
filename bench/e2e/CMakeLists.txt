# End-to-end latency (capture to 3-D target and to alarm), CPU per node and
# dropped frames, the system run as the demo runs it (deploy/run-local.sh).
# CI runs it briefly (15 s of scenario); the full run is 60 s (bench/README.md).
add_executable(bench_e2e bench_e2e.cpp)
target_include_directories(bench_e2e PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(bench_e2e PRIVATE panoptes_bus panoptes_node panoptes_proto panoptes_sim)
target_compile_definitions(bench_e2e PRIVATE BUILD_DIR="${PROJECT_BINARY_DIR}" SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(bench_e2e camera_node tracker_node fusion_node alarm_node panoptes panoptes_site panoptes_report)
panoptes_warnings(bench_e2e)
# A smoke run: passes when the system ran and latency to 3-D targets and to
# alarms was measured (bench_e2e exits 1 otherwise). Its targets are
# absolute times (--strict), which a shared CI machine cannot hold; the
# demo test checks the same run's accuracy, events and drops.
add_test(NAME Bench.EndToEndSmoke COMMAND bench_e2e --seconds 15)
set_tests_properties(Bench.EndToEndSmoke PROPERTIES LABELS "bench;smoke" RUN_SERIAL TRUE TIMEOUT 150)
# Eight cameras around the standard area with the recording on (each
# tracker's --record, then the mosaic and map), briefly: it keeps working.
# The capacity targets (bench/README.md, Capacity) are for the full run.
add_test(NAME Bench.EndToEndEightCamerasRecordSmoke COMMAND bench_e2e --cameras 8 --record --seconds 10)
set_tests_properties(Bench.EndToEndEightCamerasRecordSmoke PROPERTIES LABELS "bench;smoke" RUN_SERIAL TRUE TIMEOUT 240)
