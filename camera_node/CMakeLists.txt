# camera_node
#   panoptes_sources  the camera core: frame sources (video file, image folder,
#                     device or stream URL, the synthetic world), no DDS
#   camera_node       the node (main.cpp, node/)
add_library(panoptes_sources STATIC
  src/file_sources.cpp
  src/capture.cpp
  src/synthetic.cpp
  src/make_source.cpp)
target_include_directories(panoptes_sources PUBLIC include)
target_link_libraries(panoptes_sources
  PUBLIC panoptes_config opencv_core
  PRIVATE panoptes_sim opencv_videoio opencv_imgcodecs)
panoptes_warnings(panoptes_sources)

add_executable(camera_node main.cpp node/camera_node.cpp)
target_include_directories(camera_node PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(camera_node PRIVATE panoptes_node panoptes_sources panoptes_frame_codec opencv_imgproc)
panoptes_warnings(camera_node)
