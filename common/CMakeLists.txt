# common/: libraries every node shares.
#   panoptes_util    time, percentiles, the assignment solver, Expected/Error,
#                    the heap trim after a backlog
#                    (no DDS, no logging; cores may use it)
#   panoptes_geometry the camera model (intrinsics, distortion, pose, project,
#                    unproject, rays, ground hits), chessboard calibration,
#                    ground polygons and segments (zones, tripwires)
#   panoptes_appearance a person's look (upper and lower body hue-saturation
#                    histograms): measured by the tracker, compared by fusion
#   panoptes_config  site/scenario loading and checks (no DDS; cores may use it)
#   panoptes_logging the one spdlog format
#   panoptes_bus     the bus API with the Fast DDS and Cyclone DDS backends
#   panoptes_node    flags, status, shutdown, runNode (what every main uses)
#   panoptes_frame_codec frames between cv::Mat and msg::Frame (raw, JPEG)
#   panoptes_file_io little-endian integers, CRC-32, write loop, folder fsync
#   panoptes_recording a camera's recording file and the track overlay

add_library(panoptes_util STATIC src/time.cpp src/assignment.cpp src/heap_trim.cpp)
target_include_directories(panoptes_util PUBLIC include)
target_compile_features(panoptes_util PUBLIC cxx_std_20)
panoptes_warnings(panoptes_util)

add_library(panoptes_appearance STATIC src/appearance/appearance.cpp)
target_include_directories(panoptes_appearance PUBLIC include)
target_link_libraries(panoptes_appearance PUBLIC opencv_core PRIVATE opencv_imgproc)
target_compile_features(panoptes_appearance PUBLIC cxx_std_20)
panoptes_warnings(panoptes_appearance)

add_library(panoptes_geometry STATIC src/geometry/camera_model.cpp src/geometry/chessboard.cpp src/geometry/ground.cpp)
target_include_directories(panoptes_geometry PUBLIC include)
target_link_libraries(panoptes_geometry
  PUBLIC panoptes_proto panoptes_util opencv_core
  PRIVATE opencv_calib3d opencv_imgproc opencv_imgcodecs)
target_compile_features(panoptes_geometry PUBLIC cxx_std_20)
panoptes_warnings(panoptes_geometry)

add_library(panoptes_config STATIC src/config.cpp src/config_checks.cpp)
target_include_directories(panoptes_config PUBLIC include)
target_link_libraries(panoptes_config PUBLIC panoptes_proto panoptes_util)
panoptes_warnings(panoptes_config)

add_library(panoptes_logging STATIC src/logging.cpp)
target_include_directories(panoptes_logging PUBLIC include)
target_link_libraries(panoptes_logging PUBLIC spdlog::spdlog panoptes_util PRIVATE protobuf::libprotobuf)
panoptes_warnings(panoptes_logging)

# The default loopback profiles are compiled in from deploy/dds/, so there is
# one copy of each (a participant opened without a profile stays on loopback).
set(_profiles_cpp ${CMAKE_CURRENT_BINARY_DIR}/default_profiles.cpp)
add_custom_command(
  OUTPUT ${_profiles_cpp}
  COMMAND ${CMAKE_COMMAND}
    -DFASTDDS_XML=${PROJECT_SOURCE_DIR}/deploy/dds/fastdds-loopback.xml
    -DCYCLONEDDS_XML=${PROJECT_SOURCE_DIR}/deploy/dds/cyclonedds-loopback.xml
    -DOUT=${_profiles_cpp}
    -P ${PROJECT_SOURCE_DIR}/cmake/EmbedProfiles.cmake
  DEPENDS ${PROJECT_SOURCE_DIR}/deploy/dds/fastdds-loopback.xml
          ${PROJECT_SOURCE_DIR}/deploy/dds/cyclonedds-loopback.xml
          ${PROJECT_SOURCE_DIR}/cmake/EmbedProfiles.cmake
  COMMENT "Embedding deploy/dds loopback profiles")

# Each backend is compiled against its own generated envelope.h (fastddsgen
# and idlc write headers of the same name), so they are separate targets.
add_library(panoptes_bus_fastdds OBJECT src/bus/fastdds_backend.cpp)
target_include_directories(panoptes_bus_fastdds PRIVATE include src)
target_link_libraries(panoptes_bus_fastdds PRIVATE panoptes_envelope_fastdds panoptes_util spdlog::spdlog)
panoptes_warnings(panoptes_bus_fastdds)

add_library(panoptes_bus_cyclone OBJECT src/bus/cyclone_backend.cpp)
target_include_directories(panoptes_bus_cyclone PRIVATE include src)
target_link_libraries(panoptes_bus_cyclone PRIVATE panoptes_envelope_cyclone panoptes_util spdlog::spdlog)
panoptes_warnings(panoptes_bus_cyclone)

add_library(panoptes_bus STATIC
  src/bus/topics.cpp
  src/bus/participant.cpp
  src/bus/payload_checks.cpp
  ${_profiles_cpp})
target_include_directories(panoptes_bus PUBLIC include PRIVATE src)
target_link_libraries(panoptes_bus
  PUBLIC panoptes_proto panoptes_util
  PRIVATE panoptes_bus_fastdds panoptes_bus_cyclone panoptes_envelope_fastdds panoptes_envelope_cyclone
          panoptes_logging Threads::Threads)
panoptes_warnings(panoptes_bus)

# One file a job: the flags (flags.cpp the parser, node_options.cpp the
# common and DDS flags), the site (node_site.cpp), status (node_status.cpp),
# shutdown (node_shutdown.cpp), stamps ahead of the clock (node_clock.cpp)
# and runNode (node_run.cpp).
add_library(panoptes_node STATIC
  src/flags.cpp
  src/node_options.cpp
  src/node_site.cpp
  src/node_status.cpp
  src/node_shutdown.cpp
  src/node_clock.cpp
  src/node_run.cpp)
target_include_directories(panoptes_node PUBLIC include)
target_link_libraries(panoptes_node PUBLIC panoptes_bus panoptes_config panoptes_logging Threads::Threads)
target_compile_definitions(panoptes_node PRIVATE PANOPTES_VERSION="${PROJECT_VERSION}")
panoptes_warnings(panoptes_node)

# Frames between cv::Mat and msg::Frame (raw or JPEG); no DDS.
add_library(panoptes_frame_codec STATIC src/frame_codec.cpp)
target_include_directories(panoptes_frame_codec PUBLIC include)
target_link_libraries(panoptes_frame_codec PUBLIC panoptes_proto opencv_core PRIVATE opencv_imgcodecs opencv_imgproc)
panoptes_warnings(panoptes_frame_codec)

# What a node taking a site's frames refuses before they are queued: the
# camera, its shape, the clock, the writer holding its channel; no DDS.
add_library(panoptes_frame_gate STATIC src/frame_gate.cpp)
target_include_directories(panoptes_frame_gate PUBLIC include)
target_link_libraries(panoptes_frame_gate PUBLIC panoptes_frame_codec panoptes_config panoptes_util PRIVATE panoptes_geometry)
panoptes_warnings(panoptes_frame_gate)

# What Panoptes's own file formats share: little-endian integers, CRC-32,
# a write loop, a folder's fsync (the outbox, the alarm state, recordings).
find_package(ZLIB REQUIRED)
add_library(panoptes_file_io STATIC src/file_io.cpp)
target_include_directories(panoptes_file_io PUBLIC include)
target_link_libraries(panoptes_file_io PRIVATE ZLIB::ZLIB)
target_compile_features(panoptes_file_io PUBLIC cxx_std_17)
panoptes_warnings(panoptes_file_io)

# A camera's recording (its frames as JPEG with their tracks) and the one
# drawing of tracks on a frame (annotated videos, live or from a recording).
add_library(panoptes_recording STATIC src/recording/recording.cpp src/recording/track_overlay.cpp)
target_include_directories(panoptes_recording PUBLIC include)
target_link_libraries(panoptes_recording PUBLIC panoptes_proto opencv_core PRIVATE opencv_imgproc panoptes_file_io)
panoptes_warnings(panoptes_recording)
