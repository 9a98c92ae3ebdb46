# tracker_node
add_executable(tracker_node main.cpp)
target_link_libraries(tracker_node PRIVATE panoptes_node)
panoptes_warnings(tracker_node)
