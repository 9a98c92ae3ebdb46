# libFuzzer harnesses (tests/fuzz/run.sh; docs/architecture.md, Tests and
# benchmarks). Built only with -DPANOPTES_FUZZ=ON (clang), where every
# target is compiled with -fsanitize=fuzzer-no-link,address,undefined.
#   fuzz_envelope     CDR bytes -> Envelope (Fast DDS and Cyclone DDS type
#                     support) -> bus::decodePayload of the topic's type
#   fuzz_payload      protobuf bytes -> bus::decodePayload (parse + checkPayload)
#   fuzz_frame_codec  jpegSize, jpegEnds; checkPayload then decodeFrame
#   fuzz_config       config::parseSite (text format + every check)
#   make_seeds        writes corpus/ (run.sh checks it matches)

# The two vendors' generated envelope.h share a name: one object library each.
add_library(panoptes_fuzz_fastdds OBJECT envelope_fastdds.cpp)
target_include_directories(panoptes_fuzz_fastdds PRIVATE ${PROJECT_SOURCE_DIR}/common/src)
target_link_libraries(panoptes_fuzz_fastdds PRIVATE panoptes_envelope_fastdds panoptes_bus)
panoptes_warnings(panoptes_fuzz_fastdds)
add_library(panoptes_fuzz_cyclone OBJECT envelope_cyclone.cpp)
target_link_libraries(panoptes_fuzz_cyclone PRIVATE panoptes_envelope_cyclone panoptes_bus)
panoptes_warnings(panoptes_fuzz_cyclone)

function(panoptes_fuzzer name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  panoptes_warnings(${name})
endfunction()

panoptes_fuzzer(fuzz_envelope panoptes_bus panoptes_fuzz_fastdds panoptes_fuzz_cyclone
  panoptes_envelope_fastdds panoptes_envelope_cyclone)
panoptes_fuzzer(fuzz_payload panoptes_bus)
panoptes_fuzzer(fuzz_frame_codec panoptes_bus panoptes_frame_codec)
panoptes_fuzzer(fuzz_config panoptes_config)

add_executable(make_seeds make_seeds.cpp)
target_link_libraries(make_seeds PRIVATE panoptes_bus panoptes_config panoptes_frame_codec panoptes_fuzz_fastdds
  panoptes_envelope_fastdds opencv_imgproc)
panoptes_warnings(make_seeds)

# What run.sh builds: the harnesses and the seed writer, nothing else.
add_custom_target(fuzzers DEPENDS fuzz_envelope fuzz_payload fuzz_frame_codec fuzz_config make_seeds)
