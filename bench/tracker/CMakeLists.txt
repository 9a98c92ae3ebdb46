# tracker benchmarks
#   bench_tracker_eval   the tracker on the standard scenario's four cameras (panoptes_sim), MOTA/IDF1 per method
#   bench_tracker_speed  per-frame pipeline at 640x480 with 8 targets; windowed vs full-frame search
if(TARGET panoptes_sim)
  add_executable(bench_tracker_eval bench_tracker_eval.cpp)
  target_link_libraries(bench_tracker_eval PRIVATE panoptes_tracker panoptes_sim)
  panoptes_warnings(bench_tracker_eval)
  if(BUILD_TESTING)
    add_test(NAME TrackerBench.EvalBrief COMMAND bench_tracker_eval --seconds 8)
    set_tests_properties(TrackerBench.EvalBrief PROPERTIES LABELS bench TIMEOUT 600)
  endif()
endif()
