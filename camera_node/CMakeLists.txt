# camera_node: frame sources and the synthetic world.
#   panoptes_sim       the synthetic multi-view world (no DDS, no logging)
#   panoptes_dataset   writes a dataset (videos, calibration, ground truth)
#   panoptes_sources   frame sources: file, image folder, capture, synthetic

# --- sim ---------------------------------------------------------------------
set(_standard_pbtxt ${PROJECT_SOURCE_DIR}/deploy/scenarios/standard.pbtxt)
set(_standard_cpp ${CMAKE_CURRENT_BINARY_DIR}/standard_scenario_text.cpp)
add_custom_command(
  OUTPUT ${_standard_cpp}
  COMMAND ${CMAKE_COMMAND} -DIN=${_standard_pbtxt} -DOUT=${_standard_cpp}
    -DNAME=kStandardScenarioText -P ${CMAKE_CURRENT_SOURCE_DIR}/sim/embed_scenario.cmake
  DEPENDS ${_standard_pbtxt} ${CMAKE_CURRENT_SOURCE_DIR}/sim/embed_scenario.cmake
  COMMENT "Embedding deploy/scenarios/standard.pbtxt"
  VERBATIM)

add_library(panoptes_sim STATIC
  sim/src/world.cpp
  sim/src/paths.cpp
  sim/src/render.cpp
  sim/src/standard_scenario.cpp
  ${_standard_cpp})
target_include_directories(panoptes_sim PUBLIC sim/include PRIVATE sim/src)
target_link_libraries(panoptes_sim PUBLIC panoptes_proto opencv_core PRIVATE opencv_imgproc opencv_calib3d)
target_compile_features(panoptes_sim PUBLIC cxx_std_20)
panoptes_warnings(panoptes_sim)

add_library(panoptes_sim_dataset STATIC sim/src/dataset.cpp)
target_include_directories(panoptes_sim_dataset PUBLIC sim/include)
target_link_libraries(panoptes_sim_dataset PUBLIC panoptes_sim PRIVATE opencv_videoio Threads::Threads)
panoptes_warnings(panoptes_sim_dataset)

add_executable(panoptes_dataset sim/tools/panoptes_dataset.cpp)
target_link_libraries(panoptes_dataset PRIVATE panoptes_sim_dataset panoptes_config)
panoptes_warnings(panoptes_dataset)

# --- sources -------------------------------------------------------------------
add_library(panoptes_sources STATIC
  sources/src/file_sources.cpp
  sources/src/capture.cpp
  sources/src/synthetic.cpp
  sources/src/make_source.cpp)
target_include_directories(panoptes_sources PUBLIC sources/include)
target_link_libraries(panoptes_sources
  PUBLIC panoptes_config opencv_core
  PRIVATE panoptes_sim opencv_videoio opencv_imgcodecs)
panoptes_warnings(panoptes_sources)

# --- the camera_node executable ------------------------------------------------
add_executable(camera_node main.cpp node/camera_node.cpp)
target_include_directories(camera_node PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(camera_node PRIVATE panoptes_node panoptes_sources panoptes_frame_codec opencv_imgproc)
panoptes_warnings(camera_node)

# panoptes_site: the site file of a synthetic scenario, rendered live.
add_executable(panoptes_site tools/panoptes_site.cpp)
target_link_libraries(panoptes_site PRIVATE panoptes_sim panoptes_config panoptes_node)
panoptes_warnings(panoptes_site)

# panoptes_run_eval: a recorded run scored against the synthetic world's
# ground truth (3-D accuracy, expected alarms). No DDS.
add_library(panoptes_run_eval STATIC tools/run_eval/run_eval.cpp)
target_include_directories(panoptes_run_eval PUBLIC tools)
target_link_libraries(panoptes_run_eval PUBLIC panoptes_sim panoptes_proto)
panoptes_warnings(panoptes_run_eval)

# panoptes_report: the demo's recorder and its mosaic, map and summary.
add_executable(panoptes_report
  tools/report/panoptes_report.cpp
  tools/report/run_data.cpp
  tools/report/mosaic.cpp
  tools/report/map_video.cpp
  tools/report/summary.cpp)
target_link_libraries(panoptes_report PRIVATE
  panoptes_run_eval panoptes_config panoptes_node panoptes_bus panoptes_logging
  opencv_videoio opencv_imgproc opencv_calib3d)
panoptes_warnings(panoptes_report)
