# Tests, all through ctest.
#   unit/         cores in memory, no DDS
#   integration/  real DDS participants, both vendors and across vendors
#   e2e/          real processes on synthetic multi-view video
add_subdirectory(unit)
add_subdirectory(integration)
add_subdirectory(e2e)
