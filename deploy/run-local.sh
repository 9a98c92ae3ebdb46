#!/bin/bash
# Runs the whole system locally as separate processes on the built-in
# synthetic scenario (or a scenario file, or your own site file): one camera node and one
# tracker per camera, fusion, alarms. The cameras speak Cyclone DDS and the
# rest Fast DDS, to show that they mix. Prints alarms as they happen and a
# one-line status every second. Stops at the end of the scenario (or of the
# site's video files), after --seconds, or on Ctrl-C, and then writes into
# the output folder: mosaic.avi (every camera's annotated video, drawn from
# its recording camN.rec: frames as JPEG with their tracks), map.avi
# (top-down 3-D tracks, zones, tripwires, alarms) and summary.txt/.json
# (targets, alarms, accuracy against the ground truth, latency, CPU, drops).
# The operator's console runs too: open the address it prints in a browser
# (live map, camera grid, alarms with snapshots, nodes; docs/console.md).
#   deploy/run-local.sh [--seconds N] [--scenario FILE | --config SITE] [--out DIR] [--build-dir DIR]
#                       [--camera-dds VENDOR] [--dds VENDOR] [--no-videos] [--start-in S]
#                       [--console-port PORT] [--no-console] [--annotated] [--secure]
# (--scenario: a scenario file such as deploy/scenarios/courtyard.pbtxt,
# rendered live with its ground truth in the summary. --start-in: the
# scenario's frame 0 is captured S seconds after
# the start, default 4; give more on a slow or busy machine. --console-port:
# default 8080 on 127.0.0.1, 0 for any free port. --no-videos: the trackers
# record nothing and no video is written. --annotated: also write
# each camera's annotated video, camN.annotated.avi, after the run; later,
# `panoptes_report annotate --run DIR --config SITE` does the same.
# --secure: the built-in or --scenario site secured with DDS-Security, its
# certificates and permissions provisioned into DIR/security
# (deploy/security/provision.sh), every process on Cyclone DDS with its own
# identity; a --config site that names a security_dir runs secured on its
# vendor without it. docs/security.md.)
set -uo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build="$root/build"
seconds=""
config=""
scenario=""
out="$root/build/demo"
camera_dds=cyclonedds
rest_dds=fastdds
no_videos=""
start_in=4
console_port=""   # default: 8080 for the built-in scenario, the site's console.port for yours
no_console=""
annotated=""
secure=""
vendor_given=""
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds|--config|--scenario|--out|--build-dir|--camera-dds|--dds|--start-in|--console-port)
      [ $# -ge 2 ] || { echo "run-local.sh: $1 needs a value" >&2; exit 2; } ;;
  esac
  case "$1" in
    --seconds) seconds=$2; shift ;;
    --config) config=$2; shift ;;
    --out) out=$2; shift ;;
    --build-dir) build=$2; shift ;;
    --camera-dds) camera_dds=$2; vendor_given=1; shift ;;
    --dds) rest_dds=$2; vendor_given=1; shift ;;
    --start-in) start_in=$2; shift ;;
    --console-port) console_port=$2; shift ;;
    --no-videos) no_videos=1 ;;
    --no-console) no_console=1 ;;
    --annotated) annotated=1 ;;
    --secure) secure=1 ;;
    --scenario) scenario=$2; shift ;;
    -h|--help) sed -n '2,29p' "$0"; exit 0 ;;
    *) echo "run-local.sh: unknown option $1" >&2; exit 2 ;;
  esac
  shift
done
for v in "$seconds" "$start_in"; do
  if [ -n "$v" ] && ! [[ "$v" =~ ^[0-9]+([.][0-9]+)?$ ]]; then
    echo "run-local.sh: --seconds and --start-in take a number of seconds, not '$v'" >&2
    exit 2
  fi
done
if [ -n "$scenario" ] && [ -n "$config" ]; then
  echo "run-local.sh: --scenario and --config exclude each other (a site file names its own scenario)" >&2
  exit 2
fi
if [ -n "$secure" ] && [ -n "$config" ]; then
  echo "run-local.sh: --secure secures the built-in or --scenario site; a --config site is secured by its own" \
    "dds.security_dir (deploy/security/provision.sh, docs/security.md)" >&2
  exit 2
fi
if [ -n "$scenario" ] && [ ! -r "$scenario" ]; then
  echo "run-local.sh: --scenario: cannot read '$scenario'" >&2
  exit 2
fi
if [ -n "$console_port" ] && { ! [[ "$console_port" =~ ^[0-9]+$ ]] || [ "$console_port" -gt 65535 ]; }; then
  echo "run-local.sh: --console-port takes a TCP port (0..65535), not '$console_port'" >&2
  exit 2
fi
bin="$build/bin"
for exe in camera_node tracker_node fusion_node alarm_node console_node panoptes panoptes_site panoptes_report; do
  [ -x "$bin/$exe" ] || { echo "run-local.sh: $bin/$exe not found: build first (deploy/demo.sh builds)" >&2; exit 2; }
done
mkdir -p "$out/logs" || exit 2
out=$(cd "$out" && pwd)
# What an earlier run left here would be mixed into this run's report.
rm -f "$out"/record.jsonl "$out"/timing.jsonl "$out"/alarms.jsonl "$out"/*.annotated.avi "$out"/*.rec "$out"/*.mot.txt \
  "$out"/mosaic.avi "$out"/map.avi "$out"/summary.txt "$out"/summary.json
# Our own domain partition, so two demos (or a test) on one host never mix.
export PANOPTES_PARTITION="demo-$$"
export PANOPTES_DOMAIN="${PANOPTES_DOMAIN:-0}"

if [ -z "$config" ]; then
  config="$out/site.pbtxt"
  # Frame 0 of the scenario is captured $start_in s from now, on every camera.
  # Alarms carry a snapshot of their target, for the console's review.
  if [ -n "$scenario" ]; then
    scenario=$(cd "$(dirname "$scenario")" && pwd)/$(basename "$scenario")
    source_args=(--scenario "$scenario")
  else
    source_args=(--standard)
  fi
  write_site() {
    "$bin/panoptes_site" "${source_args[@]}" --out "$config" --start-in "$start_in" --sink-jsonl "$out/alarms.jsonl" \
      --snapshots || exit 1
  }
  write_site
  if [ -n "$secure" ]; then
    # Certificates and permissions for the site's nodes and the tools; then
    # the site again, so that its start time counts from now.
    rm -rf "$out/security"
    "$root/deploy/security/provision.sh" --site "$config" --out "$out/security" --panoptes "$bin/panoptes" \
      >"$out/logs/provision.log" 2>&1 || { echo "run-local.sh: provisioning failed; see $out/logs/provision.log" >&2; exit 1; }
    write_site
    printf 'dds {\n  vendor: "cyclonedds"\n  security_dir: "security"\n}\n' >>"$config"
  fi
  # The console listens on loopback only (no login needed there).
  printf 'console {\n  listen_address: "127.0.0.1"\n  port: %s\n}\n' "${console_port:-8080}" >>"$config"
  console_port=""
  if [ -z "$seconds" ]; then
    duration=62
    if [ -n "$scenario" ]; then
      # Its duration_s (proto default 60) and 2 s for the last frames.
      duration=$(awk '/^duration_s:/ {print $2 + 2; found=1; exit} END {if (!found) print 62}' "$scenario")
    fi
    seconds=$(awk "BEGIN{print $start_in + $duration}")
  fi
fi
"$bin/panoptes" config check "$config" || exit 2
read -r site_vendor site_security < <("$bin/panoptes" config dds "$config") || exit 2
if [ "$site_security" = secured ]; then
  # A secured site is single-vendor (docs/security.md).
  if [ -n "$vendor_given" ] && { [ "$camera_dds" != "$site_vendor" ] || [ "$rest_dds" != "$site_vendor" ]; }; then
    echo "run-local.sh: $config is secured on $site_vendor; --camera-dds and --dds cannot choose another vendor" >&2
    exit 2
  fi
  camera_dds=$site_vendor
  rest_dds=$site_vendor
fi
cameras=$("$bin/panoptes" config cameras "$config") || exit 2
ncam=$(echo "$cameras" | wc -w)
[ "$ncam" -gt 0 ] || { echo "run-local.sh: $config has no enabled camera" >&2; exit 2; }
nnodes=$((2 * ncam + 2))
[ -n "$no_console" ] || nnodes=$((nnodes + 1))

node_pids=() node_names=() camera_pids=()
start() {  # name, command...
  local name=$1; shift
  "$@" >"$out/logs/$name.log" 2>&1 &
  node_pids+=($!)
  node_names+=("$name")
}
# Alive and not a zombie, read with builtins only: this runs for every node
# twice a second, and a fork per check cost ~9 % of a core at 12 cameras.
alive() {
  local stat
  { read -r stat <"/proc/$1/stat"; } 2>/dev/null || return 1
  stat=${stat##*) }  # the state follows the command name's closing paren
  [ "${stat%% *}" != Z ]
}
# SIGTERM to the given pids; whatever is still running after 5 s is killed.
terminate() {
  local p
  for p in "$@"; do kill -TERM "$p" 2>/dev/null; done
  local deadline=$(($(date +%s%N) + 5000000000))
  while [ "$(date +%s%N)" -lt $deadline ]; do
    local left=0
    for p in "$@"; do alive "$p" && left=1; done
    [ $left = 0 ] && break
    sleep 0.1
  done
  for p in "$@"; do
    if alive "$p"; then
      echo "==> pid $p ($(tr '\0' ' ' <"/proc/$p/cmdline" 2>/dev/null | cut -c1-60)) did not stop within 5 s: killed"
      kill -KILL "$p" 2>/dev/null
    fi
  done
  for p in "$@"; do wait "$p" 2>/dev/null; done
}
interrupted=0
trap 'interrupted=1' INT TERM

echo "==> $ncam camera(s) on $camera_dds; trackers, fusion and alarms on $rest_dds; output in $out"
[ "$site_security" = secured ] && echo "==> secured: DDS-Security, every process with its own certificate and permissions"
# The recorder (latency, CPU, drops) and the monitor listen before the nodes start.
"$bin/panoptes_report" record --out "$out/timing.jsonl" --config "$config" --dds "$rest_dds" >"$out/logs/recorder.log" 2>&1 &
recorder_pid=$!
"$bin/panoptes" monitor --config "$config" --dds "$rest_dds" --expect-nodes "$nnodes" --record "$out/record.jsonl" \
  ${seconds:+--seconds "$seconds"} &
monitor_pid=$!
if [ -z "$no_console" ]; then
  # --port only over a site of yours (the built-in one says its port).
  start console "$bin/console_node" --config "$config" --dds "$rest_dds" ${console_port:+--port "$console_port"}
  console_pid=${node_pids[-1]}
fi
start fusion "$bin/fusion_node" --config "$config" --dds "$rest_dds"
start alarm "$bin/alarm_node" --config "$config" --dds "$rest_dds"
for cam in $cameras; do
  record_args=()
  [ -n "$no_videos" ] || record_args=(--record "$out/$cam.rec")
  start "tracker-$cam" "$bin/tracker_node" --config "$config" --camera "$cam" --dds "$rest_dds" \
    "${record_args[@]}" --mot "$out/$cam.mot.txt"
  start "camera-$cam" "$bin/camera_node" --config "$config" --camera "$cam" --dds "$camera_dds" --exit-at-end
  camera_pids+=($!)
done
if [ -z "$no_console" ]; then
  # The console says where it listens once it does (port 0: the one it got).
  console_url=""
  for _ in $(seq 150); do
    console_url=$(sed -n 's/.*listening on \(http[^ ]*\).*/\1/p' "$out/logs/console.log" 2>/dev/null | head -1)
    [ -n "$console_url" ] || ! alive "$console_pid" && break
    sleep 0.1
  done
  if [ -n "$console_url" ]; then
    echo "==> console: $console_url  (open it in a browser: live map, camera grid, alarms, nodes)"
  else
    echo "==> the console did not start; see $out/logs/console.log"
  fi
fi

# Run until Ctrl-C, the monitor's --seconds, or every camera has reached the
# end of its source (then 2 s more, for the last frames to get through).
cameras_done_at=0
reported_dead=" "
while [ $interrupted = 0 ] && alive $monitor_pid; do
  sleep 0.5 &
  wait $! 2>/dev/null
  running=0
  for p in "${camera_pids[@]}"; do alive "$p" && running=1; done
  if [ $running = 0 ]; then
    [ $cameras_done_at != 0 ] || { cameras_done_at=$(date +%s); echo "==> every camera reached the end of its source"; }
    [ $(($(date +%s) - cameras_done_at)) -ge 2 ] && break
  fi
  for i in "${!node_pids[@]}"; do
    p=${node_pids[$i]}
    if ! alive "$p" && [[ "$reported_dead" != *" $p "* ]] && [[ "${node_names[$i]}" != camera-* ]]; then
      wait "$p"; code=$?
      echo "==> ${node_names[$i]} exited (code $code); see $out/logs/${node_names[$i]}.log"
      reported_dead+="$p "
    fi
  done
done
[ $interrupted = 1 ] && echo "==> interrupted"
echo "==> stopping"
# Nodes first (the trackers close their videos), then the listeners, which
# so see the nodes' last words.
terminate "${node_pids[@]}"
terminate $monitor_pid $recorder_pid
trap - INT TERM

echo "==> writing the mosaic, the map and the summary"
"$bin/panoptes_report" write --run "$out" --config "$config" ${no_videos:+--no-videos} ${annotated:+--annotated} \
  || echo "==> the report could not be written; see above"
echo "==> in $out: mosaic.avi, map.avi, summary.txt, summary.json, per-camera recordings (camN.rec) and MOT tracks,"
echo "    record.jsonl (every 3-D step and alarm), timing.jsonl, logs/"
exit 0
