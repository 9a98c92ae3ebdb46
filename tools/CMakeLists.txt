# tools/: front ends that are not nodes. Each is a main over the libraries.
#   panoptes            the operator tool: topic list/echo/hz, config check/cameras, monitor
#   panoptes_dataset    a scenario written as videos, calibration and ground truth
#   panoptes_site       the site file of a scenario, rendered live
#   panoptes_report     the demo's recorder; its mosaic, map and summary
#   panoptes_calibrate  intrinsics from chessboards, stereo pose, PnP
#   panoptes_moteval    MOTA, IDF1, ... of a MOTChallenge result file
find_package(OpenSSL REQUIRED)
add_executable(panoptes cli/panoptes_cli.cpp cli/security_check.cpp)
target_link_libraries(panoptes PRIVATE panoptes_node OpenSSL::Crypto)
panoptes_warnings(panoptes)

add_executable(panoptes_dataset dataset/panoptes_dataset.cpp)
target_link_libraries(panoptes_dataset PRIVATE panoptes_sim_dataset panoptes_config)
panoptes_warnings(panoptes_dataset)

add_executable(panoptes_site site/panoptes_site.cpp)
target_link_libraries(panoptes_site PRIVATE panoptes_sim panoptes_config panoptes_node)
panoptes_warnings(panoptes_site)

add_executable(panoptes_report
  report/panoptes_report.cpp
  report/run_data.cpp
  report/mosaic.cpp
  report/annotated.cpp
  report/map_video.cpp
  report/summary.cpp)
target_link_libraries(panoptes_report PRIVATE
  panoptes_eval panoptes_geometry panoptes_config panoptes_node panoptes_bus panoptes_logging
  panoptes_recording panoptes_frame_codec opencv_videoio opencv_imgproc)
panoptes_warnings(panoptes_report)

add_executable(panoptes_calibrate calibrate/panoptes_calibrate.cpp)
target_link_libraries(panoptes_calibrate PRIVATE panoptes_geometry)
panoptes_warnings(panoptes_calibrate)

add_executable(panoptes_moteval moteval/panoptes_moteval.cpp)
target_link_libraries(panoptes_moteval PRIVATE panoptes_eval)
panoptes_warnings(panoptes_moteval)
