# tracker benchmarks
#   bench_tracker_eval   the tracker on the standard scenario's four cameras (panoptes_sim), MOTA/IDF1 per method;
#                        --encodings raw,jpegQ: bytes/s per camera and the figures with JPEG frames against raw
#   bench_tracker_speed  per-frame pipeline at 640x480 with 8 targets; windowed vs full-frame search
#   bench_tracker_profile the node's frame path stage by stage (bus hop, parse, cv::Mat, tracking,
#                        publish, drawing, video encoding) beside the core alone
if(TARGET panoptes_sim)
  add_executable(bench_tracker_eval bench_tracker_eval.cpp)
  target_link_libraries(bench_tracker_eval PRIVATE panoptes_tracker panoptes_sim panoptes_eval panoptes_frame_codec)
  panoptes_warnings(bench_tracker_eval)
  if(BUILD_TESTING)
    # A smoke run of every method on 8 s: passes when it ran and scored;
    # MOTA, IDF1 and speed are printed, not checked (DefaultMeetsTargets
    # checks the default settings).
    add_test(NAME TrackerBench.EvalSmoke COMMAND bench_tracker_eval --seconds 8)
    set_tests_properties(TrackerBench.EvalSmoke PROPERTIES LABELS "bench;smoke" TIMEOUT 600)
    # The issue's targets with the default settings on the whole standard
    # scenario (60 s, four cameras; about 20 s of one core).
    add_test(NAME TrackerBench.DefaultMeetsTargets COMMAND bench_tracker_eval --only default --check)
    set_tests_properties(TrackerBench.DefaultMeetsTargets PROPERTIES LABELS bench TIMEOUT 600)
    # Frames as JPEG of quality 85 (a camera whose frames cross hosts)
    # against raw in the same run, on the standard scenario and two new
    # sites: MOTA averaged over the three within 0.02 of raw's (one site's
    # MOTA moves by +-0.03 with any small change of the input), and every
    # site at the floors of NewSitesKeepTheirFigures (bench/README.md,
    # Compressed frames, gives the figures). About 5 min of one core.
    add_test(NAME TrackerBench.JpegKeepsTracking
             COMMAND bench_tracker_eval --only default --encodings raw,jpeg85 --check --max-mota-loss 0.02
                     --loss-over-scenarios --min-mota 0.62 --min-idf1 0.58
                     --scenario standard --scenario ${PROJECT_SOURCE_DIR}/deploy/scenarios/courtyard.pbtxt
                     --scenario ${PROJECT_SOURCE_DIR}/deploy/scenarios/lobby.pbtxt)
    set_tests_properties(TrackerBench.JpegKeepsTracking PROPERTIES LABELS bench TIMEOUT 900)
    # The four sites it was not first tuned on (lobby held out), at the
    # figures reached there less 0.03 (measured with the person fit: mean
    # MOTA 0.659-0.729, IDF1 0.611-0.714, worst camera MOTA 0.534;
    # bench/README.md, New sites): a change that loses them fails here.
    # About 3 min of one core.
    set(new_sites "")
    foreach(site courtyard concourse platform lobby)
      list(APPEND new_sites --scenario ${PROJECT_SOURCE_DIR}/deploy/scenarios/${site}.pbtxt)
    endforeach()
    add_test(NAME TrackerBench.NewSitesKeepTheirFigures
             COMMAND bench_tracker_eval --only default --check --min-mota 0.62 --min-idf1 0.58 --min-camera-mota 0.50
                     ${new_sites})
    set_tests_properties(TrackerBench.NewSitesKeepTheirFigures PROPERTIES LABELS bench TIMEOUT 900)
  endif()
endif()

add_executable(bench_tracker_speed bench_tracker_speed.cpp)
target_include_directories(bench_tracker_speed PRIVATE ${PROJECT_SOURCE_DIR}/tests/unit/tracker)
target_link_libraries(bench_tracker_speed PRIVATE panoptes_tracker opencv_imgproc opencv_video)
panoptes_warnings(bench_tracker_speed)
if(BUILD_TESTING)
  # A smoke run: passes when both figures were measured; the pipeline and
  # search ratios to their baselines are printed, not checked.
  add_test(NAME TrackerBench.SpeedSmoke COMMAND bench_tracker_speed --frames 40 --repeat 1)
  set_tests_properties(TrackerBench.SpeedSmoke PROPERTIES LABELS "bench;smoke" TIMEOUT 300)
endif()

if(TARGET panoptes_sim)
  add_executable(bench_tracker_profile bench_tracker_profile.cpp)
  target_link_libraries(bench_tracker_profile PRIVATE panoptes_tracker_node panoptes_sim panoptes_frame_codec)
  panoptes_warnings(bench_tracker_profile)
  if(BUILD_TESTING)
    # Smoke runs, without and with the annotated video, raw and JPEG, and
    # with the recording (raw frames: one encode each): pass when frames
    # came through the node (and every tracked frame is in the recording);
    # the stage figures and their ratio to the core alone are printed, not
    # checked.
    add_test(NAME TrackerBench.ProfileSmoke COMMAND bench_tracker_profile --frames 30 --warmup 10 --fps 30)
    add_test(NAME TrackerBench.ProfileAnnotateSmoke
             COMMAND bench_tracker_profile --frames 30 --warmup 10 --fps 30 --annotate --encoding jpeg)
    add_test(NAME TrackerBench.ProfileRecordSmoke
             COMMAND bench_tracker_profile --frames 30 --warmup 10 --fps 30 --record)
    set_tests_properties(TrackerBench.ProfileSmoke TrackerBench.ProfileAnnotateSmoke TrackerBench.ProfileRecordSmoke
                         PROPERTIES LABELS "bench;smoke" TIMEOUT 120)
  endif()
endif()
