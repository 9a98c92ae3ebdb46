# sim/: the synthetic multi-view world (no DDS, no logging, no clock).
#   panoptes_sim          scenario -> world: cameras, walkers, rendering, ground truth, expected events
#   panoptes_sim_dataset  writes a world as a dataset (videos, calibration, ground truth)
set(_standard_pbtxt ${PROJECT_SOURCE_DIR}/deploy/scenarios/standard.pbtxt)
set(_standard_cpp ${CMAKE_CURRENT_BINARY_DIR}/standard_scenario_text.cpp)
add_custom_command(
  OUTPUT ${_standard_cpp}
  COMMAND ${CMAKE_COMMAND} -DIN=${_standard_pbtxt} -DOUT=${_standard_cpp}
    -DNAME=kStandardScenarioText -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_scenario.cmake
  DEPENDS ${_standard_pbtxt} ${CMAKE_CURRENT_SOURCE_DIR}/embed_scenario.cmake
  COMMENT "Embedding deploy/scenarios/standard.pbtxt"
  VERBATIM)

add_library(panoptes_sim STATIC
  src/world.cpp
  src/paths.cpp
  src/render.cpp
  src/standard_scenario.cpp
  ${_standard_cpp})
target_include_directories(panoptes_sim PUBLIC include PRIVATE src)
target_link_libraries(panoptes_sim PUBLIC panoptes_proto panoptes_geometry opencv_core PRIVATE panoptes_config opencv_imgproc opencv_calib3d)
target_compile_features(panoptes_sim PUBLIC cxx_std_20)
panoptes_warnings(panoptes_sim)

add_library(panoptes_sim_dataset STATIC src/dataset.cpp)
target_include_directories(panoptes_sim_dataset PUBLIC include)
target_link_libraries(panoptes_sim_dataset PUBLIC panoptes_sim PRIVATE opencv_videoio Threads::Threads)
panoptes_warnings(panoptes_sim_dataset)
