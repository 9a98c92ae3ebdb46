# eval/: scoring against ground truth, one implementation each (no DDS, no
# clock): MOTChallenge files and the CLEAR-MOT / identity metrics (mot.hpp),
# 3-D targets against the synthetic world's walkers (targets.hpp), alarms
# against its expected events (events.hpp). Used by the benches, the report
# and the tests.
add_library(panoptes_eval STATIC src/events.cpp src/mot.cpp src/targets.cpp)
target_include_directories(panoptes_eval PUBLIC include)
target_link_libraries(panoptes_eval PUBLIC panoptes_sim panoptes_proto panoptes_util opencv_core)
target_compile_features(panoptes_eval PUBLIC cxx_std_20)
panoptes_warnings(panoptes_eval)
