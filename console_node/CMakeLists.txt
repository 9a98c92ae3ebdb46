# console_node: the operator's console (issue 14, docs/console.md).
#   panoptes_console   the core: site state, camera health, alarms and their
#                      acknowledgements, metrics text, logins and sessions,
#                      camera pictures (no DDS, no clock)
#   console_node       the executable: the bus in, HTTP(S) out (cpp-httplib)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(OpenSSL REQUIRED)
find_library(CRYPT_LIBRARY crypt REQUIRED)

add_library(panoptes_console STATIC
  src/settings.cpp
  src/site_state.cpp
  src/site_map.cpp
  src/metrics.cpp
  src/auth.cpp
  src/frames.cpp
  src/json.cpp)
target_include_directories(panoptes_console PUBLIC include)
target_link_libraries(panoptes_console
  PUBLIC panoptes_proto panoptes_util panoptes_config
  PRIVATE panoptes_geometry panoptes_frame_codec opencv_imgproc opencv_imgcodecs ${CRYPT_LIBRARY})
target_compile_features(panoptes_console PUBLIC cxx_std_20)
panoptes_warnings(panoptes_console)

set(_web_files index.html login.html console.js login.js console.css favicon.svg)
set(_web_deps)
foreach(_f IN LISTS _web_files)
  list(APPEND _web_deps ${CMAKE_CURRENT_SOURCE_DIR}/web/${_f})
endforeach()
set(_web_cpp ${CMAKE_CURRENT_BINARY_DIR}/web_files.cpp)
add_custom_command(
  OUTPUT ${_web_cpp}
  COMMAND ${CMAKE_COMMAND} -DDIR=${CMAKE_CURRENT_SOURCE_DIR}/web "-DFILES=${_web_files}" -DOUT=${_web_cpp}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_web.cmake
  DEPENDS ${_web_deps} ${CMAKE_CURRENT_SOURCE_DIR}/embed_web.cmake
  COMMENT "Embedding console_node/web"
  VERBATIM)

add_executable(console_node main.cpp node/console_node.cpp node/http_server.cpp ${_web_cpp})
target_include_directories(console_node PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/node)
target_link_libraries(console_node PRIVATE panoptes_node panoptes_console panoptes_frame_gate PkgConfig::HTTPLIB OpenSSL::Crypto OpenSSL::SSL)
panoptes_warnings(console_node)
