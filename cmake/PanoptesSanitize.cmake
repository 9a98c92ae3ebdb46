# Build-wide sanitizer options (docs/architecture.md, Tests and benchmarks).
#
#   -DPANOPTES_SANITIZE=address,undefined   every target compiled and linked
#       with -fsanitize=<list>; UBSan findings abort (-fno-sanitize-recover),
#       so a test that hits one fails. tests/sanitize.sh uses it (build-asan).
#   -DPANOPTES_FUZZ=ON   (clang only) the libFuzzer harnesses of tests/fuzz and
#       only the libraries they link; every target is compiled with
#       -fsanitize=fuzzer-no-link,address,undefined so libFuzzer sees the
#       project's coverage, the harnesses link -fsanitize=fuzzer.
#       tests/fuzz/run.sh uses it (build-fuzz).
# These are global flags on purpose: a sanitizer needs every object of the
# program (generated protobuf and DDS type code too) built the same way.
set(PANOPTES_SANITIZE "" CACHE STRING "Sanitizers for every target, e.g. address,undefined")
option(PANOPTES_FUZZ "Build only the libFuzzer harnesses (tests/fuzz; clang)" OFF)

if(PANOPTES_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "PANOPTES_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang")
  endif()
  if(PANOPTES_SANITIZE STREQUAL "")
    set(PANOPTES_SANITIZE address,undefined)
  endif()
endif()

if(NOT PANOPTES_SANITIZE STREQUAL "")
  set(_san -fsanitize=${PANOPTES_SANITIZE} -fno-omit-frame-pointer)
  if(PANOPTES_SANITIZE MATCHES "undefined")
    list(APPEND _san -fno-sanitize-recover=undefined)
  endif()
  add_compile_options(${_san})
  add_link_options(${_san})
  if(PANOPTES_FUZZ)
    add_compile_options(-fsanitize=fuzzer-no-link)
  endif()
endif()
