# idlc writes into CMAKE_CURRENT_BINARY_DIR, so it gets a folder of its own
# (its envelope.h would clash with fastddsgen's). idlc_generate makes an
# INTERFACE target carrying the .c; it is compiled once, here.
idlc_generate(TARGET panoptes_envelope_cyclone_gen FILES ${CMAKE_CURRENT_SOURCE_DIR}/../envelope.idl)
add_library(panoptes_envelope_cyclone STATIC)
target_link_libraries(panoptes_envelope_cyclone PRIVATE panoptes_envelope_cyclone_gen PUBLIC CycloneDDS::ddsc)
target_include_directories(panoptes_envelope_cyclone PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
set_target_properties(panoptes_envelope_cyclone PROPERTIES POSITION_INDEPENDENT_CODE ON)
