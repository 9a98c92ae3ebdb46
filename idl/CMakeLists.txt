# Code generated from idl/: protoc for the payloads and configs, fastddsgen
# and idlc for the Envelope. All output goes to the build tree; fastddsgen
# and idlc write headers of the same name, so each has its own folder.

# --- protobuf: bus payloads (proto3) and configuration (proto2) ------------
set(PANOPTES_PROTOS
  panoptes/geometry.proto
  panoptes/frame.proto
  panoptes/tracks2d.proto
  panoptes/targets3d.proto
  panoptes/alarm.proto
  panoptes/alarm_state.proto
  panoptes/status.proto
  panoptes/console.proto
  panoptes/recording.proto
  panoptes/config/calibration.proto
  panoptes/config/camera.proto
  panoptes/config/tracker.proto
  panoptes/config/fusion.proto
  panoptes/config/rules.proto
  panoptes/config/dds.proto
  panoptes/config/console.proto
  panoptes/config/scenario.proto
  panoptes/config/site.proto
)
add_library(panoptes_proto STATIC ${PANOPTES_PROTOS})
set(_proto_out ${CMAKE_CURRENT_BINARY_DIR}/proto)
file(MAKE_DIRECTORY ${_proto_out})
protobuf_generate(TARGET panoptes_proto LANGUAGE cpp
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PROTOC_OUT_DIR ${_proto_out})
target_include_directories(panoptes_proto PUBLIC ${_proto_out})
target_link_libraries(panoptes_proto PUBLIC protobuf::libprotobuf)
set_target_properties(panoptes_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)
add_library(panoptes::proto ALIAS panoptes_proto)

# --- fastddsgen: Envelope type support for Fast DDS ------------------------
set(_fastdds_out ${CMAKE_CURRENT_BINARY_DIR}/fastdds)
set(_fastdds_src
  ${_fastdds_out}/envelope.cxx
  ${_fastdds_out}/envelope.h
  ${_fastdds_out}/envelopePubSubTypes.cxx
  ${_fastdds_out}/envelopePubSubTypes.h)
# fastddsgen -d fails when the folder does not exist; no -typeobject (with it
# no data flows between vendors, docs/dds.md).
add_custom_command(
  OUTPUT ${_fastdds_src}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_fastdds_out}
  COMMAND ${FASTDDSGEN} -replace -d ${_fastdds_out} ${CMAKE_CURRENT_SOURCE_DIR}/envelope.idl
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/envelope.idl
  COMMENT "fastddsgen envelope.idl"
  VERBATIM)
add_library(panoptes_envelope_fastdds STATIC ${_fastdds_src})
target_include_directories(panoptes_envelope_fastdds PUBLIC ${_fastdds_out})
target_link_libraries(panoptes_envelope_fastdds PUBLIC fastrtps fastcdr)
set_target_properties(panoptes_envelope_fastdds PROPERTIES POSITION_INDEPENDENT_CODE ON)

# --- idlc: Envelope type support for Cyclone DDS (C) ------------------------
add_subdirectory(cyclone)
