# Benchmarks: each prints its figures beside a baseline measured in the same
# run and their ratio (these machines are noisy). CI runs each briefly.
add_subdirectory(bus)
add_subdirectory(sim)
add_subdirectory(camera)
add_subdirectory(tracker)
add_subdirectory(fusion)
add_subdirectory(alarm)
add_subdirectory(e2e)
add_subdirectory(soak)
