# common/ unit tests: config, flags, time, assignment, geometry, frame codec,
# the heap trim after a backlog,
# the bus's payload checks, the recording file and track overlay, messages
# of the next release (schema_upgrade_test), the tests' file helper (no DDS).
add_executable(common_unit_tests
  appearance_test.cpp
  assignment_test.cpp
  camera_model_test.cpp
  chessboard_test.cpp
  config_test.cpp
  flags_test.cpp
  frame_codec_test.cpp
  frame_gate_test.cpp
  heap_trim_test.cpp
  writer_hold_test.cpp
  logging_test.cpp
  payload_checks_test.cpp
  recording_test.cpp
  schema_upgrade_test.cpp
  sequence_tracker_test.cpp
  test_files_test.cpp)
target_link_libraries(common_unit_tests PRIVATE panoptes_config panoptes_bus panoptes_node panoptes_geometry panoptes_appearance
  panoptes_frame_codec panoptes_frame_gate panoptes_recording
  opencv_calib3d opencv_imgproc opencv_imgcodecs GTest::gtest_main)
target_include_directories(common_unit_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests)
panoptes_warnings(common_unit_tests)
gtest_discover_tests(common_unit_tests PROPERTIES LABELS unit)
