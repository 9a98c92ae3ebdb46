# camera_node against a real RTSP server (issue 15): the fixture
# panoptes_test_rtsp (tests/support/rtsp_server.cpp, gst-rtsp-server, H.264
# by x264enc, 127.0.0.1 only) and the tests that run it beside a real
# camera_node: an outage and reconnect, a frozen stream, a server that never
# answers, a wrong path and wrong credentials. Without gst-rtsp-server
# (deploy/setup.sh --tests installs it) one test reports them skipped.
find_package(PkgConfig REQUIRED)
pkg_check_modules(GST_RTSP_SERVER IMPORTED_TARGET gstreamer-rtsp-server-1.0 gstreamer-app-1.0)
if(NOT GST_RTSP_SERVER_FOUND)
  add_test(NAME CameraRtsp.Skipped
    COMMAND sh -c "echo 'skipped: gstreamer-rtsp-server-1.0 not found by pkg-config (deploy/setup.sh --tests installs libgstrtspserver-1.0-dev)'; exit 77")
  set_tests_properties(CameraRtsp.Skipped PROPERTIES LABELS e2e SKIP_RETURN_CODE 77)
  return()
endif()

add_executable(panoptes_test_rtsp ${PROJECT_SOURCE_DIR}/tests/support/rtsp_server.cpp)
target_link_libraries(panoptes_test_rtsp PRIVATE PkgConfig::GST_RTSP_SERVER opencv_videoio)
panoptes_warnings(panoptes_test_rtsp)

# About 50 s in all; one camera_node (three in the credentials test) and one
# server at a time, so it may run beside other tests.
add_executable(rtsp_capture_test rtsp_capture_test.cpp)
target_include_directories(rtsp_capture_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(rtsp_capture_test PRIVATE panoptes_bus opencv_videoio opencv_imgproc GTest::gtest_main)
target_compile_definitions(rtsp_capture_test PRIVATE BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
add_dependencies(rtsp_capture_test camera_node alarm_node panoptes_test_rtsp)
panoptes_warnings(rtsp_capture_test)
gtest_discover_tests(rtsp_capture_test PROPERTIES LABELS e2e TIMEOUT 90 DISCOVERY_TIMEOUT 30)

# bench/camera/bench_capture briefly (bench/README.md has its full run): an
# RTSP camera and a file source through camera_node to tracker_node; it
# exits 1 when either delivered no tracks. Figures printed, not checked.
add_dependencies(bench_capture panoptes_test_rtsp)
add_test(NAME Bench.CaptureSmoke COMMAND bench_capture --seconds 3)
set_tests_properties(Bench.CaptureSmoke PROPERTIES LABELS "bench;smoke" TIMEOUT 120)
