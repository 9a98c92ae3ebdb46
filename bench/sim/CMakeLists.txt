# sim benchmark: live synthetic rendering rate against a frame copy and a
# per-frame ground warp measured in the same run.
add_executable(bench_sim_render bench_sim_render.cpp)
target_link_libraries(bench_sim_render PRIVATE panoptes_sim opencv_imgproc)
panoptes_warnings(bench_sim_render)
if(BUILD_TESTING)
  # A smoke run: passes when the rates were measured; the ratios are printed, not checked.
  add_test(NAME SimBench.RenderSmoke COMMAND bench_sim_render --seconds 1)
  set_tests_properties(SimBench.RenderSmoke PROPERTIES LABELS "bench;smoke" TIMEOUT 120)
endif()
