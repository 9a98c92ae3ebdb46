# fusion_node
#   panoptes_fusion     the fusion core: calibration, time alignment,
#                       association, triangulation, 3-D tracking (no DDS)
#   panoptes_calibrate  the calibration command (intrinsics, stereo, pnp)
#   fusion_node         the node (bus adapter + main)

add_library(panoptes_fusion STATIC
  src/assignment.cpp
  src/camera_model.cpp
  src/chessboard.cpp
  src/fusion.cpp
  src/time_alignment.cpp
  src/triangulation.cpp)
target_include_directories(panoptes_fusion PUBLIC include PRIVATE src)
target_link_libraries(panoptes_fusion
  PUBLIC panoptes_proto opencv_core
  PRIVATE opencv_calib3d opencv_imgproc opencv_imgcodecs)
target_compile_features(panoptes_fusion PUBLIC cxx_std_20)
panoptes_warnings(panoptes_fusion)

add_executable(panoptes_calibrate tools/panoptes_calibrate.cpp)
target_link_libraries(panoptes_calibrate PRIVATE panoptes_fusion)
panoptes_warnings(panoptes_calibrate)

add_executable(fusion_node main.cpp node/fusion_node.cpp)
target_include_directories(fusion_node PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(fusion_node PRIVATE panoptes_node panoptes_fusion)
panoptes_warnings(fusion_node)
