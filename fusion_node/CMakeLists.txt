# fusion_node
#   panoptes_fusion     the fusion core: time alignment, association,
#                       triangulation, 3-D tracking, when to step (no DDS)
#   fusion_node         the node (bus adapter + main)

add_library(panoptes_fusion STATIC
  src/fusion.cpp
  src/step_clock.cpp
  src/time_alignment.cpp
  src/triangulation.cpp)
target_include_directories(panoptes_fusion PUBLIC include PRIVATE src)
target_link_libraries(panoptes_fusion
  PUBLIC panoptes_proto panoptes_geometry panoptes_appearance panoptes_util opencv_core
  PRIVATE opencv_calib3d opencv_imgproc)
target_compile_features(panoptes_fusion PUBLIC cxx_std_20)
panoptes_warnings(panoptes_fusion)

add_executable(fusion_node main.cpp node/fusion_node.cpp)
target_include_directories(fusion_node PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(fusion_node PRIVATE panoptes_node panoptes_fusion)
panoptes_warnings(fusion_node)
