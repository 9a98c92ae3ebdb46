# fusion_node
add_executable(fusion_node main.cpp)
target_link_libraries(fusion_node PRIVATE panoptes_node)
panoptes_warnings(fusion_node)
