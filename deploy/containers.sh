#!/bin/bash
# Builds and runs deploy/docker-compose.yml, unchanged, with Docker where a
# Docker engine answers and with Podman where none does (docs/deploy.md).
#
#   deploy/containers.sh [--engine docker|podman] [--build-dir DIR] COMMAND [ARGS...]
#
#   build     the base image when it is missing (Podman, or Docker with no
#             registry: made here with mmdebstrap from Debian's packages),
#             then `docker-compose build`; prints each image's size
#   up        `docker-compose up -d ARGS`, then waits until every service
#             is running (and `site` has exited 0); prints the start time
#   *         any other docker-compose command, as it is (down, ps, logs,
#             stop, config, ...)
#
# With Podman, docker-compose talks to Podman's Docker-compatible API (a
# `podman system service` on a socket under DIR/container, started when
# needed and ending by itself when idle), with the settings of
# DIR/container/containers.conf: the runc runtime and explicit ulimits
# (crun fails here on RLIMIT_NOFILE). podman-compose (Debian 12: 1.0.3) is
# not used: it ignores `scale:` and the `depends_on` conditions the file
# relies on.
#
# Environment: the compose file's variables (deploy/.env) and
#   PANOPTES_BASE_TAR   a root file system tarball to import as the base
#                       image instead of running mmdebstrap
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build="$root/build"
engine=""
usage() { sed -n '2,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "${BASH_SOURCE[0]}"; }
while [ $# -gt 0 ]; do
  case "$1" in
    --engine) engine=${2:-}; shift ;;
    --build-dir) build=${2:-}; shift ;;
    -h|--help) usage; exit 0 ;;
    -*) echo "containers.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
    *) break ;;
  esac
  shift
done
[ $# -gt 0 ] || { echo "containers.sh: no command (build, up, or a docker-compose command; see --help)" >&2; exit 2; }
command=$1; shift

compose_file="$root/deploy/docker-compose.yml"
state="$build/container"
mkdir -p "$state"
command -v docker-compose >/dev/null ||
  { echo "containers.sh: docker-compose not found (Debian: apt-get install docker-compose; deploy/setup.sh installs it)" >&2; exit 1; }

docker_answers() { command -v docker >/dev/null && timeout 10 docker info >/dev/null 2>&1; }
if [ -z "$engine" ]; then
  if [ -n "${DOCKER_HOST:-}" ] || docker_answers; then engine=docker
  elif command -v podman >/dev/null; then engine=podman
  else
    echo "containers.sh: no Docker engine answers and podman is not installed (Debian: apt-get install podman)" >&2
    exit 1
  fi
fi
case "$engine" in
  docker) cli=docker ;;
  podman)
    cli=podman
    command -v podman >/dev/null || { echo "containers.sh: --engine podman: podman is not installed" >&2; exit 1; }
    [ "$(id -u)" -eq 0 ] || { echo "containers.sh: Podman is run as root here (host network and IPC, runc)" >&2; exit 1; }
    export CONTAINERS_CONF="$state/containers.conf"
    cat >"$CONTAINERS_CONF" <<'EOF'
# Written by deploy/containers.sh: what Podman needs on these hosts.
[containers]
default_ulimits = ["nofile=1024:1024", "nproc=4096:4096"]
[engine]
runtime = "runc"
EOF
    socket="$state/podman.sock"
    export DOCKER_HOST="unix://$socket"
    ;;
  *) echo "containers.sh: --engine must be docker or podman, not '$engine'" >&2; exit 2 ;;
esac
# Podman's API service: started when nothing answers on the socket (before
# each docker-compose command: it ends after 60 s without a request, so it
# may have ended during a long step). Containers do not depend on it.
podman_service() {
  podman --remote --url "$DOCKER_HOST" version >/dev/null 2>&1 && return
  rm -f "$socket"
  setsid podman system service --time 60 "$DOCKER_HOST" >>"$state/podman-service.log" 2>&1 </dev/null &
  for _ in $(seq 100); do
    podman --remote --url "$DOCKER_HOST" version >/dev/null 2>&1 && return
    sleep 0.1
  done
  echo "containers.sh: podman system service did not answer on $socket; its log: $state/podman-service.log" >&2
  exit 1
}
compose() {
  [ "$engine" = podman ] && podman_service
  docker-compose -f "$compose_file" "$@"
}

# The Dockerfile's base images, debian:12 and debian:12-slim.
base_image() {
  if $cli image inspect debian:12 >/dev/null 2>&1 && $cli image inspect debian:12-slim >/dev/null 2>&1; then return; fi
  if [ "$engine" = docker ] && timeout 120 docker pull -q debian:12 >/dev/null 2>&1 &&
     timeout 120 docker pull -q debian:12-slim >/dev/null 2>&1; then
    return
  fi
  local tar=${PANOPTES_BASE_TAR:-$state/debian-12.tar}
  if [ ! -s "$tar" ]; then
    command -v mmdebstrap >/dev/null ||
      { echo "containers.sh: no debian:12 image and no registry; mmdebstrap makes one (apt-get install mmdebstrap)" >&2; exit 1; }
    echo "==> making the base image debian:12 with mmdebstrap (Debian's packages, as apt here gets them)"
    local t0=$SECONDS
    # Without documentation and locales, as Debian's -slim image (manuals
    # stay: openjdk's postinst, for fastddsgen, fails without
    # /usr/share/man/man1); dpkg without a sync per file, as in Docker's own
    # Debian images (the build stage's apt then takes minutes less).
    mmdebstrap --variant=minbase --format=tar --quiet --dpkgopt=force-unsafe-io \
      --dpkgopt='path-exclude=/usr/share/doc/*' \
      --dpkgopt='path-include=/usr/share/doc/*/copyright' --dpkgopt='path-exclude=/usr/share/locale/*' \
      --dpkgopt='path-exclude=/usr/share/info/*' \
      bookworm "$tar.part"
    mv "$tar.part" "$tar"
    echo "    $(du -h "$tar" | cut -f1) in $((SECONDS - t0)) s: $tar"
  fi
  $cli import --change 'CMD ["/bin/bash"]' "$tar" debian:12 >/dev/null
  $cli tag debian:12 debian:12-slim
}

image_sizes() {
  local img
  for img in "${PANOPTES_IMAGE:-panoptes:latest}" "${PANOPTES_MOSQUITTO_IMAGE:-panoptes-mosquitto:latest}"; do
    local bytes
    bytes=$($cli image inspect --format '{{.Size}}' "$img" 2>/dev/null) || { echo "    $img: not built"; continue; }
    echo "    $img: $(awk -v b="$bytes" 'BEGIN { printf "%.0f MB", b / 1e6 }')"
  done
}

case "$command" in
  build)
    echo "==> building the images with $engine (docker-compose build)"
    base_image
    t0=$SECONDS
    compose build "$@"
    echo "==> images built in $((SECONDS - t0)) s; sizes:"
    image_sizes
    ;;
  up)
    t0=$(date +%s.%N)
    # Returns once every container is created and started, the nodes after
    # `site` ran to success (depends_on conditions).
    compose up -d "$@"
    # Then each container of the project must be running, `site` exited 0.
    # One engine call per look (docker-compose ps takes seconds).
    project=$(printf '%s' "${COMPOSE_PROJECT_NAME:-deploy}" | tr 'A-Z' 'a-z' | tr -cd 'a-z0-9_-')
    deadline=$((SECONDS + 60)) steady=0
    while :; do
      states=$($cli ps -a --filter "label=com.docker.compose.project=$project" --format '{{.Names}} {{.Status}}')
      waiting=$(printf '%s\n' "$states" | awk '
        $1 ~ /_site_[0-9]+$/ { if ($2 != "Exited" || $3 != "(0)") print $1 " (" $2 " " $3 ")"; next }
        NF && $2 != "Up" { print $1 " (" $2 ")" }')
      if printf '%s\n' "$states" | grep -q '_site_[0-9]* Exited ([1-9]'; then
        echo "containers.sh: the site service failed:" >&2; compose logs site >&2; exit 1
      fi
      # Running at two looks a second apart: not a node that fails at once.
      if [ -z "$waiting" ] && [ -n "$states" ]; then
        steady=$((steady + 1)); [ $steady -ge 2 ] && break
      else
        steady=0
      fi
      if [ $SECONDS -gt $deadline ]; then
        echo "containers.sh: not up 60 s after docker-compose up; not running: $(echo $waiting)" >&2
        exit 1
      fi
      sleep 1
    done
    echo "==> up: $(printf '%s\n' "$states" | grep -c ' Up') containers running" \
         "$(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a - 1 }') s after 'up'"
    ;;
  *)
    compose "$command" "$@"
    ;;
esac
