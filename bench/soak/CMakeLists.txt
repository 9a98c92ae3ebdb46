# Soak (issue 13): the whole system looping a scenario for a long time, each
# node's RSS over time and its slope after a warm-up. The documented run is
# one hour (bench/README.md, Soak); CI runs it for 75 s so that it keeps
# working (passes when every node ran and reported throughout; too short to
# judge a slope, so not --strict).
add_executable(bench_soak bench_soak.cpp)
target_include_directories(bench_soak PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(bench_soak PRIVATE panoptes_bus panoptes_node panoptes_proto panoptes_sim)
target_compile_definitions(bench_soak PRIVATE BUILD_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(bench_soak camera_node tracker_node fusion_node alarm_node console_node panoptes_site)
panoptes_warnings(bench_soak)
add_test(NAME Bench.SoakSmoke COMMAND bench_soak --seconds 75 --warmup 30 --every 15)
set_tests_properties(Bench.SoakSmoke PROPERTIES LABELS "bench;smoke" RUN_SERIAL TRUE TIMEOUT 180)
