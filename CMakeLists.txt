cmake_minimum_required(VERSION 3.25)
project(panoptes VERSION 0.1.0 LANGUAGES C CXX
  DESCRIPTION "Multi-camera surveillance tracker over DDS")

# idlc emits C, so C is enabled (without it the link misses <Type>_desc).
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# Every executable lands in build/bin, where the scripts and tests find them.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(PanoptesWarnings)
# Sanitizer builds (tests/sanitize.sh: build-asan) and the libFuzzer build
# (tests/fuzz/run.sh: build-fuzz, clang only, its harnesses and what they
# link, no tests). Both apply to every target, generated code included.
include(PanoptesSanitize)
if(PANOPTES_FUZZ)
  set(BUILD_TESTING OFF CACHE BOOL "" FORCE)
endif()
include(CTest)

find_package(Threads REQUIRED)
find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)
find_package(CycloneDDS REQUIRED)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs videoio video calib3d features2d)
find_package(Protobuf 3.21 REQUIRED)
find_package(spdlog 1.10 REQUIRED)
find_package(fmt REQUIRED)
find_program(FASTDDSGEN fastddsgen REQUIRED)

if(BUILD_TESTING)
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()
find_package(benchmark QUIET)

# Data flows down this list: schemas, shared libraries (bus, config,
# geometry), the synthetic world and the evaluation, the four nodes, the
# tools that drive and score them, the benchmarks.
add_subdirectory(idl)
add_subdirectory(common)
if(PANOPTES_FUZZ)
  add_subdirectory(tests/fuzz)
  return()
endif()
add_subdirectory(sim)
add_subdirectory(eval)
add_subdirectory(camera_node)
add_subdirectory(tracker_node)
add_subdirectory(fusion_node)
add_subdirectory(alarm_node)
add_subdirectory(console_node)
add_subdirectory(tools)
add_subdirectory(bench)

# `cmake --install build --prefix /usr/local` puts the nodes and tools on a
# host (docs/deploy.md), with the DDS profiles and the standard scenario.
install(TARGETS camera_node tracker_node fusion_node alarm_node console_node panoptes panoptes_site panoptes_calibrate panoptes_report
        RUNTIME DESTINATION bin)
install(DIRECTORY deploy/dds/ DESTINATION share/panoptes/dds)
install(FILES deploy/scenarios/standard.pbtxt DESTINATION share/panoptes/scenarios)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
