# alarm benchmarks
#   bench_alarm_speed  step time, 200 targets x 50 rules, against bare point-in-polygon
#   bench_alarm_eval   ground-truth tracks of the standard scenario vs expected events
add_executable(bench_alarm_speed bench_alarm_speed.cpp)
target_link_libraries(bench_alarm_speed PRIVATE panoptes_alarm)
panoptes_warnings(bench_alarm_speed)
if(BUILD_TESTING)
  add_test(NAME bench_alarm_speed COMMAND bench_alarm_speed --seconds 0.5)
  set_tests_properties(bench_alarm_speed PROPERTIES LABELS bench)
endif()

add_executable(bench_alarm_eval bench_alarm_eval.cpp)
target_link_libraries(bench_alarm_eval PRIVATE panoptes_alarm panoptes_sim)
panoptes_warnings(bench_alarm_eval)
if(BUILD_TESTING)
  add_test(NAME bench_alarm_eval COMMAND bench_alarm_eval --check)
  set_tests_properties(bench_alarm_eval PROPERTIES LABELS bench)
endif()
