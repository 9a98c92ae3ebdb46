# console tests: the console core in memory (site state, camera health,
# alarms and acknowledgements, metrics text, logins and sessions, pictures)
# and the console section of the site config.
add_executable(console_unit_tests
  site_state_test.cpp
  metrics_test.cpp
  auth_test.cpp
  frames_test.cpp
  config_test.cpp)
target_link_libraries(console_unit_tests PRIVATE panoptes_console panoptes_sim panoptes_frame_codec
  opencv_imgcodecs opencv_imgproc GTest::gtest_main)
panoptes_warnings(console_unit_tests)
gtest_discover_tests(console_unit_tests PROPERTIES LABELS unit)
