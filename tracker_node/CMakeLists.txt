# tracker_node
#   panoptes_tracker   the 2-D detection and tracking core (no DDS, no logging)
#   panoptes_tracker_node the node's adapter (node/)
#   tracker_node       the executable (main.cpp)

add_library(panoptes_tracker STATIC
  src/appearance.cpp
  src/association.cpp
  src/color_model.cpp
  src/config_check.cpp
  src/detection.cpp
  src/person_fit.cpp
  src/geometry.cpp
  src/lifecycle.cpp
  src/search.cpp
  src/template_match.cpp
  src/tracker.cpp)
target_include_directories(panoptes_tracker PUBLIC include PRIVATE src)
target_compile_features(panoptes_tracker PUBLIC cxx_std_20)
target_link_libraries(panoptes_tracker
  PUBLIC panoptes_proto panoptes_geometry panoptes_appearance panoptes_util opencv_core
  PRIVATE opencv_imgproc opencv_video)
panoptes_warnings(panoptes_tracker)
add_library(panoptes::tracker ALIAS panoptes_tracker)

# The adapter is a library of its own so that bench_tracker_profile runs the
# node's real frame path in its process.
add_library(panoptes_tracker_node STATIC node/tracker_node.cpp node/recorder.cpp)
target_include_directories(panoptes_tracker_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(panoptes_tracker_node
  PUBLIC panoptes_node panoptes_tracker panoptes_recording panoptes_frame_gate opencv_videoio
  PRIVATE panoptes_eval panoptes_frame_codec opencv_imgcodecs opencv_imgproc)
panoptes_warnings(panoptes_tracker_node)

add_executable(tracker_node main.cpp)
target_link_libraries(tracker_node PRIVATE panoptes_tracker_node)
panoptes_warnings(tracker_node)
