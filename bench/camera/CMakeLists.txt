# camera_node publish rate beside the synthetic rendering rate (same run).
add_executable(bench_camera_publish bench_camera_publish.cpp)
target_include_directories(bench_camera_publish PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(bench_camera_publish PRIVATE panoptes_bus panoptes_config panoptes_sim panoptes_node)
target_compile_definitions(bench_camera_publish PRIVATE BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
add_dependencies(bench_camera_publish camera_node)
panoptes_warnings(bench_camera_publish)
add_test(NAME Bench.CameraPublish COMMAND bench_camera_publish --seconds 1)
set_tests_properties(Bench.CameraPublish PROPERTIES LABELS bench TIMEOUT 120)
