# camera_node publish rate beside the synthetic rendering rate (same run).
add_executable(bench_camera_publish bench_camera_publish.cpp)
target_include_directories(bench_camera_publish PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(bench_camera_publish PRIVATE panoptes_bus panoptes_config panoptes_sim panoptes_node)
target_compile_definitions(bench_camera_publish PRIVATE BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
add_dependencies(bench_camera_publish camera_node)
panoptes_warnings(bench_camera_publish)
# A smoke run: passes when the bench ran to its end and frames arrived for
# every vendor pair (it exits 1 when none did); its fps and ratio to the
# rendering rate are printed, not checked.
add_test(NAME Bench.CameraPublishSmoke COMMAND bench_camera_publish --seconds 1)
set_tests_properties(Bench.CameraPublishSmoke PROPERTIES LABELS "bench;smoke" TIMEOUT 120)

# The capture path: an RTSP camera (panoptes_test_rtsp, built with the tests
# when gst-rtsp-server is there) through camera_node to tracker_node, beside
# a file source. Without the server it measures the file source and says
# the RTSP row was skipped. Its smoke run (with the RTSP tests,
# tests/rtsp/CMakeLists.txt) checks that tracks arrive from both sources.
add_executable(bench_capture bench_capture.cpp)
target_include_directories(bench_capture PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(bench_capture PRIVATE panoptes_bus panoptes_config panoptes_sim panoptes_node opencv_videoio)
target_compile_definitions(bench_capture PRIVATE BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
add_dependencies(bench_capture camera_node tracker_node)
panoptes_warnings(bench_capture)
