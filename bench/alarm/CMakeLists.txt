# alarm benchmarks
#   bench_alarm_speed  step time, 200 targets x 50 rules, against bare point-in-polygon
#   bench_alarm_eval   the standard scenario's expected events vs alarms on ground-truth
#                      tracks and on fusion output (ground-truth boxes, tracker)
add_executable(bench_alarm_speed bench_alarm_speed.cpp)
target_link_libraries(bench_alarm_speed PRIVATE panoptes_alarm)
panoptes_warnings(bench_alarm_speed)
if(BUILD_TESTING)
  # Median step CPU time at most 4x the same run's bare point-in-polygon
  # baseline, the work a step must at least do (no absolute time: the
  # machine is shared). Measured 1.04-1.11 (7 runs of 0.5 s at load 6-9 on
  # 2 cores); 4x leaves room for noise and for engine changes, and at
  # today's baseline (0.06 ms) it is still a quarter of the issue's 1 ms.
  add_test(NAME bench_alarm_speed COMMAND bench_alarm_speed --seconds 0.5 --max-ratio 4)
  set_tests_properties(bench_alarm_speed PROPERTIES LABELS bench)
endif()

# The two fusion inputs of the standard scenario (ground-truth boxes + noise,
# the tracker on rendered frames), for any bench that runs the fusion core.
add_library(panoptes_bench_observations STATIC observations.cpp)
target_include_directories(panoptes_bench_observations PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(panoptes_bench_observations PUBLIC panoptes_fusion panoptes_sim panoptes_tracker panoptes_eval
  PRIVATE panoptes_config)
panoptes_warnings(panoptes_bench_observations)

add_executable(bench_alarm_eval bench_alarm_eval.cpp)
target_link_libraries(bench_alarm_eval PRIVATE panoptes_alarm panoptes_alarm_messages panoptes_bench_observations)
panoptes_warnings(bench_alarm_eval)
if(BUILD_TESTING)
  add_test(NAME bench_alarm_eval COMMAND bench_alarm_eval --input gt,boxes --check)
  # The tracker's output on the 4 x 900 rendered frames, as
  # bench_fusion_eval_tracker recorded it (the tracker is about 50 s on one
  # core; the replay a second).
  add_test(NAME bench_alarm_eval_tracker COMMAND bench_alarm_eval --input tracker --check
           --replay ${CMAKE_BINARY_DIR}/bench_tracker_{scenario}.bin)
  set_tests_properties(bench_alarm_eval PROPERTIES LABELS bench TIMEOUT 120)
  set_tests_properties(bench_alarm_eval_tracker PROPERTIES LABELS bench TIMEOUT 300
                       FIXTURES_REQUIRED standard_tracker_recording)
endif()
