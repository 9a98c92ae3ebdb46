# alarm_node: rules, alarm lifecycle and sinks.
#   panoptes_alarm        the core: rules on 3-D targets, alarm lifecycle, intake checks
#                         (intake.cpp: what is refused) (no DDS, no clock):
#                         engine.cpp (build, step), lifecycle, slots (the slot table),
#                         rules/ (one evaluator per rule kind)
#   panoptes_alarm_snapshot  JPEG crops of a target from the latest frames (no DDS)
#   panoptes_alarm_outbox a sink's outbox on disk: CRC'd records in segments, a delivery cursor
#                         (no DDS, no alarm types)
#   panoptes_alarm_state  the node's state file: announced active alarms (no DDS)
#   panoptes_alarm_sinks  log, JSON lines, webhook (libcurl; TLS, auth header, HMAC signature),
#                         MQTT (libmosquitto; TLS, login), command hook (clean environment);
#                         a worker per sink over its outbox
#   panoptes_alarm_messages  the node adapter's conversions: Targets3D to the core's targets,
#                         the core's alarms to msg::Alarm (no DDS; unit-tested)
#   alarm_node            the executable (node adapter over panoptes_node)
find_package(PkgConfig REQUIRED)
find_package(CURL REQUIRED)
find_package(OpenSSL REQUIRED)
pkg_check_modules(MOSQUITTO REQUIRED IMPORTED_TARGET libmosquitto)

add_library(panoptes_alarm STATIC
  src/engine.cpp
  src/intake.cpp
  src/lifecycle.cpp
  src/schedule.cpp
  src/slots.cpp
  src/rules/rule.cpp
  src/rules/zone_intrusion.cpp
  src/rules/tripwire.cpp
  src/rules/loitering.cpp
  src/rules/speed.cpp
  src/rules/crowding.cpp
  src/rules/target_lost.cpp
  src/rules/camera_health.cpp)
target_include_directories(panoptes_alarm PUBLIC include PRIVATE src)
target_link_libraries(panoptes_alarm PUBLIC panoptes_proto panoptes_util panoptes_geometry PRIVATE panoptes_config)
target_compile_features(panoptes_alarm PUBLIC cxx_std_20)
panoptes_warnings(panoptes_alarm)

# Snapshots: the target cut from a camera's latest frame (the camera model, OpenCV).
add_library(panoptes_alarm_snapshot STATIC src/snapshot.cpp)
target_include_directories(panoptes_alarm_snapshot PUBLIC include)
target_link_libraries(panoptes_alarm_snapshot
  PUBLIC panoptes_proto panoptes_geometry opencv_core
  PRIVATE panoptes_frame_codec opencv_imgcodecs)
panoptes_warnings(panoptes_alarm_snapshot)

add_library(panoptes_alarm_outbox STATIC src/outbox.cpp)
target_include_directories(panoptes_alarm_outbox PUBLIC include)
target_link_libraries(panoptes_alarm_outbox PRIVATE panoptes_file_io)
target_compile_features(panoptes_alarm_outbox PUBLIC cxx_std_17)
panoptes_warnings(panoptes_alarm_outbox)

# The node's state file: the alarms it announced as active, atomic replace, checked on load (no DDS).
add_library(panoptes_alarm_state STATIC src/state_file.cpp)
target_include_directories(panoptes_alarm_state PUBLIC include)
target_link_libraries(panoptes_alarm_state PUBLIC panoptes_proto panoptes_util PRIVATE panoptes_file_io)
target_compile_features(panoptes_alarm_state PUBLIC cxx_std_20)
panoptes_warnings(panoptes_alarm_state)

add_library(panoptes_alarm_sinks STATIC
  src/sink_set.cpp
  src/outputs/webhook_output.cpp
  src/outputs/mqtt_output.cpp
  src/outputs/command_output.cpp)
target_include_directories(panoptes_alarm_sinks PUBLIC include)
target_link_libraries(panoptes_alarm_sinks
  PUBLIC panoptes_proto panoptes_alarm_outbox Threads::Threads
  PRIVATE panoptes_config CURL::libcurl PkgConfig::MOSQUITTO OpenSSL::Crypto)
panoptes_warnings(panoptes_alarm_sinks)

add_library(panoptes_alarm_messages STATIC node/messages.cpp)
target_include_directories(panoptes_alarm_messages PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(panoptes_alarm_messages PUBLIC panoptes_proto panoptes_alarm)
panoptes_warnings(panoptes_alarm_messages)

add_executable(alarm_node main.cpp node/alarm_node.cpp)
target_include_directories(alarm_node PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(alarm_node PRIVATE panoptes_node panoptes_alarm panoptes_alarm_messages panoptes_alarm_sinks
  panoptes_alarm_snapshot panoptes_alarm_state panoptes_frame_gate)
panoptes_warnings(alarm_node)
