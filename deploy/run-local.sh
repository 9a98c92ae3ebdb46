#!/bin/bash
# Runs the whole system locally as separate processes on the built-in
# synthetic scenario (or your own site file): one camera node and one
# tracker per camera, fusion, alarms. The cameras speak Cyclone DDS and the
# rest Fast DDS, to show that they mix. Prints alarms as they happen and a
# one-line status every second. Ctrl-C stops everything cleanly.
#   deploy/run-local.sh [--seconds N] [--config SITE] [--out DIR] [--build-dir DIR]
set -uo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build="$root/build"
seconds=""
config=""
out="$root/build/demo"
camera_dds=cyclonedds
rest_dds=fastdds
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds=$2; shift ;;
    --config) config=$2; shift ;;
    --out) out=$2; shift ;;
    --build-dir) build=$2; shift ;;
    --camera-dds) camera_dds=$2; shift ;;
    --dds) rest_dds=$2; shift ;;
    -h|--help) sed -n '2,8p' "$0"; exit 0 ;;
    *) echo "run-local.sh: unknown option $1" >&2; exit 2 ;;
  esac
  shift
done
bin="$build/bin"
mkdir -p "$out/logs"
# Our own domain partition, so two demos (or a test) on one host never mix.
export PANOPTES_PARTITION="demo-$$"
export PANOPTES_DOMAIN="${PANOPTES_DOMAIN:-0}"

if [ -z "$config" ]; then
  config="$out/site.pbtxt"
  # Frame 0 of the scenario is captured 4 s from now, on every camera.
  "$bin/panoptes_site" --standard --out "$config" --start-in 4 --sink-jsonl "$out/alarms.jsonl" || exit 1
  [ -n "$seconds" ] || seconds=66
fi
"$bin/panoptes" config check "$config" || exit 2
cameras=$("$bin/panoptes" config cameras "$config") || exit 2
ncam=$(echo "$cameras" | wc -w)

pids=()
start() {  # name, command...
  local name=$1; shift
  "$@" >"$out/logs/$name.log" 2>&1 &
  pids+=($!)
}
stop_all() {
  trap - INT TERM
  echo "==> stopping"
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null; done
  echo "==> logs in $out/logs, alarms in $out/alarms.jsonl, record in $out/record.jsonl"
}
trap 'stop_all; exit 0' INT TERM

echo "==> $ncam camera(s) on $camera_dds; trackers, fusion and alarms on $rest_dds"
start fusion "$bin/fusion_node" --config "$config" --dds "$rest_dds"
start alarm "$bin/alarm_node" --config "$config" --dds "$rest_dds"
for cam in $cameras; do
  start "tracker-$cam" "$bin/tracker_node" --config "$config" --camera "$cam" --dds "$rest_dds" \
    --annotate "$out/$cam.annotated.avi" --mot "$out/$cam.mot.txt"
  start "camera-$cam" "$bin/camera_node" --config "$config" --camera "$cam" --dds "$camera_dds" --exit-at-end
done
"$bin/panoptes" monitor --dds "$rest_dds" --expect-nodes $((2 * ncam + 2)) --record "$out/record.jsonl" \
  ${seconds:+--seconds "$seconds"}
stop_all
