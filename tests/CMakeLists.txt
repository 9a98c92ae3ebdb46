# Tests, all through ctest.
#   unit/         cores in memory, no DDS
#   integration/  real DDS participants, both vendors and across vendors
#   e2e/          real processes on synthetic multi-view video, faults
#   deploy/       docker-compose, Dockerfile, units and profiles are consistent
#   lab/          several hosts as network namespaces
#   demo/         the README's demo and what it writes
#   console/      the console in a real browser and scraped by a real Prometheus
#   rtsp/         camera_node against a real RTSP server (gst-rtsp-server)
add_subdirectory(unit)
add_subdirectory(integration)
add_subdirectory(e2e)
add_subdirectory(deploy)
add_subdirectory(lab)
add_subdirectory(demo)
add_subdirectory(console)
add_subdirectory(rtsp)
