# Deployment files: docker-compose.yml, Dockerfile, systemd units, DDS profiles.
# deploy_files_test.sh: the compose file (docker-compose config, with and
# without deploy/.env), each service's program against the build output,
# the Dockerfile's stages against deploy/setup.sh and the binaries' linked
# libraries, the site and per-camera scripts run for real with the real
# nodes (loopback, a partition of their own), the systemd units verified.
add_test(NAME Deploy.FilesAgreeWithBuild
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/deploy_files_test.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/bin)
set_tests_properties(Deploy.FilesAgreeWithBuild PROPERTIES LABELS integration TIMEOUT 180)

# The compose deployment built and run for real (deploy/containers.sh with
# Docker, or Podman and an mmdebstrap base image): the standard scenario's
# expected alarms in the data volume's JSON lines and at a subscriber of the
# mosquitto container, then `down`. Skipped (exit 77) without an engine. A
# cold build (apt in the build stage, the compile) takes 10-15 min on 2
# cores; later runs reuse the engine's layer cache. Run alone: the whole
# system on the host's two cores.
add_test(NAME Deploy.ComposeRunsForReal
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/container_test.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR} ${PROJECT_BINARY_DIR}/bin)
set_tests_properties(Deploy.ComposeRunsForReal PROPERTIES LABELS "container;e2e" SKIP_RETURN_CODE 77 RUN_SERIAL TRUE TIMEOUT 1800)
