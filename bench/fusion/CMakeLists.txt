# fusion benchmarks
#   bench_fusion_eval   accuracy on the standard scenario (simulator ground truth,
#                       MOT files, or the 2-D tracker live on rendered frames)
#   bench_fusion_speed  step time for 1..16 cameras and 1..64 targets
add_executable(bench_fusion_speed bench_fusion_speed.cpp)
target_link_libraries(bench_fusion_speed PRIVATE panoptes_fusion opencv_calib3d)
panoptes_warnings(bench_fusion_speed)

add_executable(bench_fusion_eval bench_fusion_eval.cpp)
target_link_libraries(bench_fusion_eval PRIVATE panoptes_bench_observations panoptes_config)
panoptes_warnings(bench_fusion_eval)

if(BUILD_TESTING)
  # A smoke run: passes when the step-time table was measured; its --check
  # is an absolute time (8 cameras x 32 targets <= 1 ms), not for ctest.
  add_test(NAME FusionBench.SpeedSmoke COMMAND bench_fusion_speed --brief)
  add_test(NAME bench_fusion_eval COMMAND bench_fusion_eval --seconds 20 --check)
  # Fusion of the real 2-D tracker's output over the whole standard
  # scenario (RMSE <= 0.20 m, MODA >= 0.90): a tracker change that makes
  # second boxes on one person shows here as false 3-D targets.
  # It records the tracker's output for bench_alarm_eval_tracker, which
  # replays it (the tracker runs once; replayed alarms equal live ones).
  add_test(NAME bench_fusion_eval_tracker COMMAND bench_fusion_eval --tracker --check
           --record ${CMAKE_BINARY_DIR}/bench_tracker_{scenario}.bin)
  set_tests_properties(bench_fusion_eval_tracker PROPERTIES FIXTURES_SETUP standard_tracker_recording)
  set_tests_properties(bench_fusion_eval bench_fusion_eval_tracker PROPERTIES LABELS bench)
  set_tests_properties(FusionBench.SpeedSmoke PROPERTIES LABELS "bench;smoke")
  set_tests_properties(bench_fusion_eval_tracker PROPERTIES TIMEOUT 900)
endif()
