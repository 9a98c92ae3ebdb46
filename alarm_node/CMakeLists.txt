# alarm_node
add_executable(alarm_node main.cpp)
target_link_libraries(alarm_node PRIVATE panoptes_node)
panoptes_warnings(alarm_node)
