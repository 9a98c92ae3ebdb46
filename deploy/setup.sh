#!/bin/bash
# Installs the Debian 12 packages Panoptes needs (as root or through sudo),
# then configures and builds it into build/. Safe to run again: it only
# installs what is missing and rebuilds what changed.
#   deploy/setup.sh [--no-install] [--build-dir DIR] [--werror] [--tests]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build="$root/build"
install=1
with_tests=0
werror=""   # unset: keep what the build folder has (no rebuild between demo and test)
while [ $# -gt 0 ]; do
  case "$1" in
    --no-install) install=0 ;;
    --build-dir) build=$2; shift ;;
    --werror) werror=ON ;;
    --tests) with_tests=1 ;;
    *) echo "setup.sh: unknown option $1" >&2; exit 2 ;;
  esac
  shift
done

packages=(
  build-essential cmake ninja-build pkg-config git
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools
  cyclonedds-dev cyclonedds-tools
  libopencv-dev libprotobuf-dev protobuf-compiler
  libspdlog-dev libfmt-dev
  libgtest-dev libgmock-dev googletest libbenchmark-dev
  libcurl4-openssl-dev libmosquitto-dev mosquitto
  libcpp-httplib-dev libssl-dev openssl zlib1g-dev
  iproute2 procps docker-compose
)
# What only the tests need (deploy/test.sh passes --tests): a real browser
# and a real Prometheus server for the console's tests; a real RTSP server
# for the capture tests (tests/rtsp: gst-rtsp-server, appsrc and videoconvert
# from -base, rtph264pay from -good, x264enc from -ugly); the container
# test's engine where Docker has none (tests/deploy/container_test.sh:
# Podman with runc, catatonit for `init: true`, netavark, mmdebstrap for the
# base image) and an MQTT subscriber; clang with its sanitizer and libFuzzer
# runtimes for the fuzz harnesses (tests/fuzz/run.sh; gcc's ASan and UBSan
# runtimes, for tests/sanitize.sh, come with build-essential). The demo and
# the image's build stage go without them.
test_packages=(chromium chromium-driver python3-selenium prometheus
  libgstrtspserver-1.0-dev gstreamer1.0-plugins-base gstreamer1.0-plugins-good gstreamer1.0-plugins-ugly
  podman runc catatonit netavark mmdebstrap mosquitto-clients
  clang libclang-rt-14-dev)
[ "$with_tests" = 1 ] && packages+=("${test_packages[@]}")

if [ "$install" = 1 ]; then
  missing=()
  for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    sudo=""
    if [ "$(id -u)" -ne 0 ]; then
      command -v sudo >/dev/null || { echo "setup.sh: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
      sudo=sudo
    fi
    echo "==> installing ${#missing[@]} Debian package(s): ${missing[*]}"
    $sudo env DEBIAN_FRONTEND=noninteractive apt-get update -qq
    $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}"
  fi
fi

echo "==> configuring $build"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo ${werror:+-DPANOPTES_WERROR=$werror} >/dev/null
echo "==> building (this takes a few minutes the first time)"
cmake --build "$build" -j "$(nproc)"
