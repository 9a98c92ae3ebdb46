#!/bin/bash
# The compose deployment for real: deploy/containers.sh builds the images
# (Docker, or Podman with a base image made by mmdebstrap) and runs
# deploy/docker-compose.yml unchanged on the standard scenario. Asserts:
# every service comes up; every expected event of the scenario is raised
# (panoptes_report on the monitor's /data/record.jsonl), and each alarm of
# the bus reaches both sinks, the JSON-lines file in the data volume and a
# subscriber of the mosquitto container, raised and cleared, exactly once;
# `down` leaves no container of the project. Prints the images' sizes and
# the start time.
#   container_test.sh SOURCE_DIR BUILD_DIR BIN_DIR
# Exit 77 (ctest: skipped) when there is neither a Docker engine nor
# Podman, or Podman without root.
#
# Network: every container shares the host's network; the nodes use their
# built-in loopback DDS profiles (a partition of this test's own), the
# broker listens on 127.0.0.1 only (no configuration file), the console on
# 127.0.0.1. The image build's apt reaches the package mirror the host's
# apt uses, as deploy/setup.sh does.
set -euo pipefail
src=$1 build=$2 bin=$3
work="$build/container-test"
log() { echo "[container] $*"; }
fail() { echo "[container] FAIL: $*" >&2; exit 1; }

if command -v docker >/dev/null && timeout 10 docker info >/dev/null 2>&1; then engine=docker
elif command -v podman >/dev/null && [ "$(id -u)" -eq 0 ]; then engine=podman
else
  echo "SKIPPED: no Docker engine answers and no Podman run as root here (deploy/setup.sh --tests installs podman)"
  exit 77
fi
for t in docker-compose mosquitto_sub python3; do
  command -v $t >/dev/null || fail "$t is not installed (deploy/setup.sh --tests installs it)"
done

free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
rm -rf "$work/data"
mkdir -p "$work/data"
# The nodes run as the image's user.
chown 10001:10001 "$work/data"
export COMPOSE_PROJECT_NAME=panoptes-ctest
export PANOPTES_DATA_DIR="$work/data" PANOPTES_UID=10001 PANOPTES_GID=10001
export PANOPTES_PARTITION="ctest-container-$$" PANOPTES_START_IN=30
export PANOPTES_MQTT_PORT=$(free_port) PANOPTES_CONSOLE_PORT=$(free_port)
run() { bash "$src/deploy/containers.sh" --engine "$engine" --build-dir "$build" "$@"; }

sub_pid=""
cleanup() {
  [ -n "$sub_pid" ] && kill "$sub_pid" 2>/dev/null || true
  run down --volumes --timeout 5 >"$work/down-cleanup.log" 2>&1 || true
}
trap cleanup EXIT

log "engine: $engine; building (a cache in the engine's storage and $build/container)"
run build >"$work/build.log" 2>&1 || { tail -40 "$work/build.log" >&2; fail "the image build failed; log: $work/build.log"; }
grep -E '^(==>|    [^ ])' "$work/build.log" || true

# Whatever an earlier, interrupted run left.
run down --volumes --timeout 5 >/dev/null 2>&1 || true
run up >"$work/up.log" 2>&1 || { cat "$work/up.log" >&2; fail "the system did not come up"; }
grep -E '^==>' "$work/up.log" || true

# A subscriber to the mosquitto container's alarms, from now on (the first
# alarm comes after the scenario's frame 0, PANOPTES_START_IN s after the
# site service ran). A persistent session at QoS 1, so a reconnect loses
# nothing.
: >"$work/mqtt.txt"
(
  for _ in $(seq 60); do
    mosquitto_sub -h 127.0.0.1 -p "$PANOPTES_MQTT_PORT" -i "ctest-sub-$$" -c -q 1 -t 'panoptes/alarms/#' -v \
      >>"$work/mqtt.txt" 2>>"$work/mqtt.err" || true
    sleep 0.5
  done
) &
sub_pid=$!

# The scenario lasts 60 s from frame 0; fusion's record of it is complete
# a few seconds later. Bounded: 30 s start + 60 s + 20 s.
scenario_s() {
  python3 - "$work/data/record.jsonl" <<'EOF'
import json, sys
first = last = None
try:
    for line in open(sys.argv[1]):
        try:
            t = json.loads(line).get("targets3d")
        except ValueError:
            continue
        if not t:
            continue
        ns = int(t.get("timeNs", t.get("time_ns", 0)))
        first = ns if first is None else first
        last = ns
except OSError:
    pass
print(0 if first is None else (last - first) / 1e9)
EOF
}
t0=$SECONDS
while [ $((SECONDS - t0)) -lt 110 ]; do
  s=$(scenario_s)
  awk -v s="$s" 'BEGIN { exit !(s >= 58) }' && break
  sleep 2
done
log "fusion recorded $(scenario_s) s of 3-D steps after $((SECONDS - t0)) s"
# The last alarms' clears: the sinks are given a few seconds.
sleep 5
run ps >"$work/ps.log" 2>&1 || true
run logs --no-color >"$work/compose.log" 2>&1 || true
# docs/deploy.md's way to watch the system: the monitor's status lines.
run logs --no-color monitor >"$work/monitor.log" 2>&1 || fail "logs monitor failed"
grep -q 'nodes [0-9]* up' "$work/monitor.log" || fail "no status line in the monitor's log ($work/monitor.log)"
log "monitor: $(grep 'nodes [0-9]* up' "$work/monitor.log" | tail -1 | sed 's/^[^|]*| *//' | cut -c1-150)"

# down: every container of the project gone.
t1=$SECONDS
run down --volumes --timeout 10 >"$work/down.log" 2>&1 || { cat "$work/down.log" >&2; fail "down failed"; }
log "down in $((SECONDS - t1)) s"
left=$($engine ps -a -q --filter "label=com.docker.compose.project=$COMPOSE_PROJECT_NAME" | wc -l)
[ "$left" -eq 0 ] || fail "$left container(s) of project $COMPOSE_PROJECT_NAME left after down"
kill "$sub_pid" 2>/dev/null || true
sub_pid=""

# The expected events, from the monitor's record of the bus.
"$bin/panoptes_report" write --run "$work/data" --config "$work/data/site.pbtxt" --no-videos >"$work/report.log" 2>&1 ||
  { cat "$work/report.log" >&2; fail "panoptes_report failed"; }
grep -A12 '^Expected events' "$work/data/summary.txt" || true

python3 - "$work" <<'EOF' || fail "alarms: see above; logs in $work (compose.log, mqtt.txt, data/)"
import json, sys, collections
work = sys.argv[1]
summary = json.load(open(f"{work}/data/summary.json"))
exp = summary["alarms"]["expected"]
print(f"[container] expected events: {int(exp['events'])}, matched {int(exp['matched'])}, missed {int(exp['missed'])}, "
      f"extra {int(exp['extra'])}")

def key(a):
    # An alarm message: its id, its state and its time (an alarm is UPDATED
    # more than once).
    return (a.get("alarm_id") or a.get("alarmId"), a.get("state"), str(a.get("time_ns") or a.get("timeNs")))

def count(lines):
    c = collections.Counter()
    for line in lines:
        line = line.strip()
        if line:
            c[key(json.loads(line))] += 1
    return c

bus = collections.Counter()
for line in open(f"{work}/data/record.jsonl"):
    try:
        a = json.loads(line).get("alarm")
    except ValueError:
        continue
    if a:
        bus[key(a)] += 1
# MQTT, "topic payload" per line: alarms on one topic per rule, and the
# sink's own status (retained "online", "offline" as its last will).
mqtt_alarms, mqtt_status = [], []
for line in open(f"{work}/mqtt.txt"):
    topic, _, payload = line.rstrip("\n").partition(" ")
    (mqtt_status if topic == "panoptes/alarms/status" else mqtt_alarms).append(payload)
print(f"[container] the MQTT sink's status topic said: {' '.join(mqtt_status) or 'nothing'}")
sinks = {"alarms.jsonl": count(open(f"{work}/data/alarms.jsonl")), "mqtt": count(mqtt_alarms)}
print(f"[container] alarm messages: bus {sum(bus.values())}, " +
      ", ".join(f"{n} {sum(c.values())}" for n, c in sinks.items()))
bad = []
if exp["events"] < 8:
    bad.append(f"only {int(exp['events'])} expected events within the run (the standard scenario has 8 in 60 s)")
for e in exp["list"]:
    if not e["matched"]:
        bad.append(f"expected {e['kind']} {e['rule_id']} of walker {int(e['walker'])} at {e['time_s']:.1f} s: not raised")
        continue
    for state in ("RAISED", "CLEARED"):
        for name, got in sinks.items():
            n = sum(v for k, v in got.items() if k[0] == e["alarm_id"] and k[1] == state)
            if n != 1:
                bad.append(f"{e['kind']} alarm {e['alarm_id']} {state}: {n} time(s) in {name}, not once")
for name, got in sinks.items():
    for k in set(bus) | set(got):
        if got[k] != bus[k]:
            bad.append(f"{name}: {k[0]} {k[1]} at {k[2]}: {got[k]} time(s), the bus carried it {bus[k]} time(s)")
for b in bad:
    print("[container]   " + b)
sys.exit(1 if bad else 0)
EOF
log "passed"
