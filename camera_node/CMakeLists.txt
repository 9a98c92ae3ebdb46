# camera_node: frame sources and the synthetic world.
add_executable(camera_node main.cpp)
target_link_libraries(camera_node PRIVATE panoptes_node)
panoptes_warnings(camera_node)
