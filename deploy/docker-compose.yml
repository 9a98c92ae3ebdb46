# Panoptes under docker-compose: the system of deploy/run-local.sh, one
# container per node (docs/deploy.md).
#
#   docker-compose -f deploy/docker-compose.yml build
#   docker-compose -f deploy/docker-compose.yml up
#
# Every setting lives in deploy/.env (read by docker-compose from this
# folder; a variable set in the shell wins). The defaults written below
# are the same as that file's, so the file works without it too.
#
# - site: a one-shot check run before any node starts. With PANOPTES_SITE
#   empty it writes the site of the standard synthetic scenario (cameras
#   rendering it live, alarms to JSON lines and to the mosquitto service);
#   either way it checks the site and that it has PANOPTES_CAMERAS cameras.
# - camera and tracker: PANOPTES_CAMERAS replicas each. A replica takes the
#   first camera of the site no other replica of its service holds (see
#   x-per-camera below), so the count is set in one place.
# - fusion, alarm, monitor: one each. mosquitto: the MQTT broker.
#
# Networking: every container shares the host's network and IPC namespace
# and, by default, the built-in loopback DDS profiles: exactly the traffic
# of run-local.sh (loopback UDP and Fast DDS shared memory), nothing on any
# other interface, and the host's own tools (panoptes monitor) see the
# system. To spread nodes over hosts, give each service group a multi-host
# profile from deploy/dds/ (docs/multi-host.md).

x-settings:
  site: &site "${PANOPTES_SITE:-/data/site.pbtxt}"
  log_level: &log_level "${PANOPTES_LOG_LEVEL:-info}"

# What every Panoptes container shares.
x-panoptes: &panoptes
  build:
    context: ..
    dockerfile: deploy/Dockerfile
    target: run
    # apt inside the build reaches the host's package mirror the way the
    # host does, with no bridge network made for it.
    network: host
  image: "${PANOPTES_IMAGE:-panoptes:latest}"
  network_mode: host
  # The built-in profiles use no shared memory (docs/dds.md); the host's IPC
  # namespace is kept for an operator's Fast DDS profile with SHM.
  ipc: host
  init: true
  user: "${PANOPTES_UID:-10001}:${PANOPTES_GID:-10001}"
  volumes:
    - "${PANOPTES_DATA_DIR:-../build/compose}:/data"
    - "${PANOPTES_SITE_DIR:-./scenarios}:/site:ro"
    - "${PANOPTES_DDS_DIR:-./dds}:/etc/panoptes/dds:ro"

x-environment: &environment
  PANOPTES_DOMAIN: "${PANOPTES_DOMAIN:-0}"
  PANOPTES_PARTITION: "${PANOPTES_PARTITION:-panoptes}"
  # Read by Cyclone DDS when a profile says ${PANOPTES_DDS_ADDRESS}
  # (deploy/dds/cyclonedds-unicast.xml).
  PANOPTES_DDS_ADDRESS: "${PANOPTES_DDS_ADDRESS:-}"

# A node: starts once the site checked, restarts when it fails.
x-node: &node
  <<: *panoptes
  restart: on-failure
  depends_on:
    site:
      condition: service_completed_successfully

# One replica per camera of the site. Each replica takes the first camera
# whose lock file (on the shared claims volume) no running replica holds,
# and runs its command with `--camera ID` added and every "{camera}" in it
# replaced by that id. The lock is held by the node itself (the inherited
# descriptor 9), so it is free again the moment the node exits, and a
# restarted replica takes a free camera again.
x-per-camera: &per-camera
  entrypoint:
    - /bin/sh
    - -euc
    - |
      role=$${1%_node}
      cameras=$$(panoptes config cameras "$$PANOPTES_SITE")
      for cam in $$cameras; do
        exec 9>"$$PANOPTES_CLAIMS/$$role-$$cam.lock"
        if flock -n 9; then
          for arg do shift; set -- "$$@" "$$(printf '%s' "$$arg" | sed "s/{camera}/$$cam/g")"; done
          echo "$$role replica: camera $$cam" >&2
          exec "$$@" --camera "$$cam"
        fi
      done
      echo "$$role replica: every camera of $$PANOPTES_SITE is taken ($$(echo $$cameras)):" \
           "more replicas than cameras; set PANOPTES_CAMERAS to the site's camera count" >&2
      exit 2
    - per-camera

services:
  site:
    <<: *panoptes
    restart: "no"
    environment:
      <<: *environment
      PANOPTES_SITE: *site
      PANOPTES_SITE_GIVEN: "${PANOPTES_SITE:-}"
      PANOPTES_CAMERAS: "${PANOPTES_CAMERAS:-4}"
      PANOPTES_START_IN: "${PANOPTES_START_IN:-10}"
      PANOPTES_MQTT_PORT: "${PANOPTES_MQTT_PORT:-1883}"
    entrypoint: [/bin/sh, -euc]
    command:
      - |
        if [ -z "$$PANOPTES_SITE_GIVEN" ]; then
          panoptes_site --standard --out "$$PANOPTES_SITE" --start-in "$$PANOPTES_START_IN" \
            --sink-jsonl /data/alarms.jsonl
          printf 'sinks {\n  id: "mqtt"\n  mqtt { host: "127.0.0.1" port: %s client_id: "panoptes-alarm" }\n}\n' \
            "$$PANOPTES_MQTT_PORT" >>"$$PANOPTES_SITE"
        fi
        panoptes config check "$$PANOPTES_SITE"
        cameras=$$(panoptes config cameras "$$PANOPTES_SITE")
        n=$$(echo $$cameras | wc -w)
        if [ "$$n" -ne "$$PANOPTES_CAMERAS" ]; then
          echo "site: $$PANOPTES_SITE has $$n camera(s) ($$(echo $$cameras)) but PANOPTES_CAMERAS is" \
               "$$PANOPTES_CAMERAS: set PANOPTES_CAMERAS=$$n in deploy/.env" >&2
          exit 2
        fi
        echo "site: $$PANOPTES_SITE checked, $$n camera(s): $$(echo $$cameras)"

  mosquitto:
    build:
      context: ..
      dockerfile: deploy/Dockerfile
      target: mosquitto
      network: host
    image: "${PANOPTES_MOSQUITTO_IMAGE:-panoptes-mosquitto:latest}"
    network_mode: host
    restart: on-failure
    # Without a configuration file mosquitto 2 listens on loopback only.
    command: [mosquitto, -p, "${PANOPTES_MQTT_PORT:-1883}"]

  camera:
    <<: [*per-camera, *node]
    scale: ${PANOPTES_CAMERAS:-4}
    environment:
      <<: *environment
      PANOPTES_SITE: *site
      PANOPTES_CLAIMS: /var/lib/panoptes/claims
      PANOPTES_DDS: "${PANOPTES_CAMERA_DDS:-cyclonedds}"
      PANOPTES_FASTDDS_PROFILE: "${PANOPTES_CAMERA_DDS_PROFILE:-}"
      PANOPTES_CYCLONEDDS_PROFILE: "${PANOPTES_CAMERA_DDS_PROFILE:-}"
    volumes:
      - "${PANOPTES_DATA_DIR:-../build/compose}:/data"
      - "${PANOPTES_SITE_DIR:-./scenarios}:/site:ro"
      - "${PANOPTES_DDS_DIR:-./dds}:/etc/panoptes/dds:ro"
      - claims:/var/lib/panoptes/claims
    command: [camera_node, --config, *site, --log-level, *log_level]

  tracker:
    <<: [*per-camera, *node]
    scale: ${PANOPTES_CAMERAS:-4}
    environment:
      <<: *environment
      PANOPTES_SITE: *site
      PANOPTES_CLAIMS: /var/lib/panoptes/claims
      PANOPTES_DDS: "${PANOPTES_TRACKER_DDS:-fastdds}"
      PANOPTES_FASTDDS_PROFILE: "${PANOPTES_TRACKER_DDS_PROFILE:-}"
      PANOPTES_CYCLONEDDS_PROFILE: "${PANOPTES_TRACKER_DDS_PROFILE:-}"
    volumes:
      - "${PANOPTES_DATA_DIR:-../build/compose}:/data"
      - "${PANOPTES_SITE_DIR:-./scenarios}:/site:ro"
      - "${PANOPTES_DDS_DIR:-./dds}:/etc/panoptes/dds:ro"
      - claims:/var/lib/panoptes/claims
    command: [tracker_node, --config, *site, --log-level, *log_level,
              --record, "/data/{camera}.rec", --mot, "/data/{camera}.mot.txt"]

  fusion:
    <<: *node
    environment:
      <<: *environment
      PANOPTES_DDS: "${PANOPTES_FUSION_DDS:-fastdds}"
      PANOPTES_FASTDDS_PROFILE: "${PANOPTES_FUSION_DDS_PROFILE:-}"
      PANOPTES_CYCLONEDDS_PROFILE: "${PANOPTES_FUSION_DDS_PROFILE:-}"
    command: [fusion_node, --config, *site, --log-level, *log_level]

  alarm:
    <<: *node
    depends_on:
      site:
        condition: service_completed_successfully
      mosquitto:
        condition: service_started
    environment:
      <<: *environment
      PANOPTES_DDS: "${PANOPTES_ALARM_DDS:-fastdds}"
      PANOPTES_FASTDDS_PROFILE: "${PANOPTES_ALARM_DDS_PROFILE:-}"
      PANOPTES_CYCLONEDDS_PROFILE: "${PANOPTES_ALARM_DDS_PROFILE:-}"
    # The sinks' outboxes (a site without data_dir: the working directory)
    # must outlive the container: /data.
    working_dir: /data
    command: [alarm_node, --config, *site, --log-level, *log_level]

  # The operator's console (docs/console.md): http://127.0.0.1:PORT/ on the
  # host (host network; loopback only unless the site's console section
  # names a password file).
  console:
    <<: *node
    environment:
      <<: *environment
      PANOPTES_DDS: "${PANOPTES_CONSOLE_DDS:-fastdds}"
      PANOPTES_FASTDDS_PROFILE: "${PANOPTES_CONSOLE_DDS_PROFILE:-}"
      PANOPTES_CYCLONEDDS_PROFILE: "${PANOPTES_CONSOLE_DDS_PROFILE:-}"
    command: [console_node, --config, *site, --log-level, *log_level, --port, "${PANOPTES_CONSOLE_PORT:-8080}"]

  # Alarms as they happen and a one-line status every second
  # (docker-compose logs -f monitor); every 3-D step and alarm to
  # /data/record.jsonl.
  monitor:
    <<: *node
    environment:
      <<: *environment
      PANOPTES_DDS: "${PANOPTES_MONITOR_DDS:-fastdds}"
      PANOPTES_FASTDDS_PROFILE: "${PANOPTES_MONITOR_DDS_PROFILE:-}"
      PANOPTES_CYCLONEDDS_PROFILE: "${PANOPTES_MONITOR_DDS_PROFILE:-}"
    command: [panoptes, monitor, --config, *site, --record, /data/record.jsonl]

volumes:
  # The per-camera lock files of the camera and tracker replicas.
  claims:
