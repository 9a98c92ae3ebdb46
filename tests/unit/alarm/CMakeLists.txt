# alarm tests: the core on scripted tracks (Alarm*), the node adapter's
# message conversions (AlarmMessages), the outbox on real files
# (AlarmOutbox*), the sinks against real servers on 127.0.0.1 (Sink*),
# outages of those servers included (SinkOutage*).
add_executable(alarm_engine_test engine_test.cpp slots_test.cpp)
target_include_directories(alarm_engine_test PRIVATE ${PROJECT_SOURCE_DIR}/alarm_node/src)
target_link_libraries(alarm_engine_test PRIVATE panoptes_alarm GTest::gtest_main)
panoptes_warnings(alarm_engine_test)
gtest_discover_tests(alarm_engine_test PROPERTIES LABELS unit)

# What the node refuses before the engine sees it (AlarmIntake): future
# stamps, lying or foreign statuses, a second writer for a camera.
add_executable(alarm_intake_test intake_test.cpp)
target_link_libraries(alarm_intake_test PRIVATE panoptes_alarm GTest::gtest_main)
panoptes_warnings(alarm_intake_test)
gtest_discover_tests(alarm_intake_test PROPERTIES LABELS unit)

# Across a restart: restored alarms go on or are cleared (AlarmRestore); the
# state file on real files in a temp folder (AlarmStateFile).
add_executable(alarm_restore_test restore_test.cpp)
target_link_libraries(alarm_restore_test PRIVATE panoptes_alarm GTest::gtest_main)
panoptes_warnings(alarm_restore_test)
gtest_discover_tests(alarm_restore_test PROPERTIES LABELS unit)

add_executable(alarm_state_file_test state_file_test.cpp)
target_link_libraries(alarm_state_file_test PRIVATE panoptes_alarm_state GTest::gtest_main)
target_include_directories(alarm_state_file_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
panoptes_warnings(alarm_state_file_test)
gtest_discover_tests(alarm_state_file_test PROPERTIES LABELS unit)

add_executable(alarm_messages_test messages_test.cpp)
target_link_libraries(alarm_messages_test PRIVATE panoptes_alarm_messages GTest::gtest_main)
panoptes_warnings(alarm_messages_test)
gtest_discover_tests(alarm_messages_test PROPERTIES LABELS unit)

add_executable(alarm_outbox_test outbox_test.cpp)
target_link_libraries(alarm_outbox_test PRIVATE panoptes_alarm_outbox GTest::gtest_main)
target_include_directories(alarm_outbox_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
panoptes_warnings(alarm_outbox_test)
gtest_discover_tests(alarm_outbox_test PROPERTIES LABELS unit)

find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB_ALARM_TEST REQUIRED IMPORTED_TARGET cpp-httplib)
pkg_check_modules(MOSQUITTO_TEST REQUIRED IMPORTED_TARGET libmosquitto)
find_package(OpenSSL REQUIRED)
# sink_security_test: TLS to the webhook and the broker (a PKI made with the
# openssl command), logins and signatures, the hook's clean environment.
add_executable(alarm_sinks_test sinks_test.cpp sink_security_test.cpp)
target_link_libraries(alarm_sinks_test PRIVATE panoptes_alarm_sinks PkgConfig::MOSQUITTO_TEST
  PkgConfig::HTTPLIB_ALARM_TEST OpenSSL::SSL OpenSSL::Crypto GTest::gtest_main)
target_include_directories(alarm_sinks_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
panoptes_warnings(alarm_sinks_test)
gtest_discover_tests(alarm_sinks_test PROPERTIES LABELS unit TIMEOUT 60)

# Snapshots: crops of rendered frames of the standard scenario.
add_executable(alarm_snapshot_test snapshot_test.cpp)
target_link_libraries(alarm_snapshot_test PRIVATE panoptes_alarm_snapshot panoptes_sim panoptes_frame_codec
  opencv_imgcodecs opencv_imgproc GTest::gtest_main)
panoptes_warnings(alarm_snapshot_test)
gtest_discover_tests(alarm_snapshot_test PROPERTIES LABELS unit TIMEOUT 60)
