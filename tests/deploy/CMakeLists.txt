# Deployment files: docker-compose.yml, Dockerfile, systemd units, DDS profiles.
# deploy_files_test.sh: the compose file (docker-compose config, with and
# without deploy/.env), each service's program against the build output,
# the Dockerfile's stages against deploy/setup.sh and the binaries' linked
# libraries, the site and per-camera scripts run for real with the real
# nodes (loopback, a partition of their own), the systemd units verified.
add_test(NAME Deploy.FilesAgreeWithBuild
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/deploy_files_test.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/bin)
set_tests_properties(Deploy.FilesAgreeWithBuild PROPERTIES LABELS integration TIMEOUT 180)
