#!/bin/bash
# Several surveillance hosts on one machine: builds them as network
# namespaces joined by a bridge (addresses that exist only inside them),
# runs the whole system spread over them on the standard scenario, prints
# the monitor's line every second, writes logs and records, and removes
# every namespace and link afterwards (also on Ctrl-C or an error).
#
#   deploy/lab.sh [--seconds N] [--build-dir DIR] [--out DIR]
#                 [--discovery unicast|server] [--link-fault HOST:AT:FOR]...
#                 [--nice N]
#
#   camhost1  10.77.0.11  camera_node cam1, cam2
#   camhost2  10.77.0.12  camera_node cam3, cam4
#   trackhost 10.77.0.21  tracker_node cam1..cam4
#   corehost  10.77.0.31  fusion_node, alarm_node, panoptes monitor (and the
#                         Fast DDS discovery server with --discovery server)
#
# --discovery unicast (default): no multicast; every node is given the four
#   host addresses as unicast peers (deploy/dds/*-unicast.xml rendered per
#   host). Cameras on Cyclone DDS, everything else on Fast DDS.
# --discovery server: every node on Fast DDS, a CLIENT of a Fast DDS
#   discovery server on corehost (deploy/dds/fastdds-discovery-server.xml).
# --link-fault HOST:AT:FOR takes HOST's link down (its port on the bridge,
#   like a cut cable) AT seconds after frame 0 of the scenario and brings it
#   back FOR seconds later (repeatable).
# --seconds N: how much of the scenario to run (default 30).
# --nice N: scheduling priority of every process of the lab (default -15).
#   The four hosts share this machine's cores with whatever else runs on it;
#   a real surveillance host is dedicated to its nodes. Without priority,
#   parallel compiles starved the cameras to 3-8 fps (0 = leave it as it is).
#
# Writes to --out (default BUILD/lab): site.pbtxt, start_ns, dds/ (the
# rendered profiles), logs/, record.jsonl (every Targets3D and alarm, from
# panoptes monitor), status.jsonl (every node status), alarms.jsonl (the
# alarm node's sink), faults.jsonl, links.tsv (bytes per host link),
# multicast.tsv (groups joined on each host's link), nodes.tsv (each node:
# host, alive at the end, exit code).
# Exit 0: ran and removed everything; 1: a node died, or something was
# left; 2: bad usage or not root.
set -uo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build="$root/build"
out=""
seconds=30
discovery=unicast
faults=()
niceness=-15
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds=${2-}; shift ;;
    --build-dir) build=${2-}; shift ;;
    --out) out=${2-}; shift ;;
    --discovery) discovery=${2-}; shift ;;
    --link-fault) faults+=("${2-}"); shift ;;
    --nice) niceness=${2-}; shift ;;
    -h|--help) awk 'NR > 1 && /^#/ {sub(/^# ?/, ""); print; next} NR > 1 {exit}' "$0"; exit 0 ;;
    *) echo "lab.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
  shift
done
die() { echo "lab.sh: $*" >&2; exit 2; }
t_start=$(date +%s%N)
say() { echo "==> [$(awk -v d=$(( $(date +%s%N) - t_start )) 'BEGIN{printf "%5.1f", d / 1e9}') s] $*"; }
[[ $seconds =~ ^[0-9]+$ ]] && [ "$seconds" -ge 5 ] || die "--seconds '$seconds': give a whole number of seconds, at least 5"
[[ $niceness =~ ^-?[0-9]+$ ]] && [ "$niceness" -ge -20 ] && [ "$niceness" -le 19 ] || die "--nice '$niceness': give -20..19"
[ "$discovery" = unicast ] || [ "$discovery" = server ] || die "--discovery '$discovery': expected unicast or server"
[ "$(id -u)" -eq 0 ] || die "needs root: it creates network namespaces with 'ip netns' (run as root or with sudo)"
command -v ip >/dev/null || die "needs 'ip' (iproute2)"
# The whole lab, this script included (it times the link faults), at one
# priority: the processes it starts inherit it.
[ "$niceness" -eq 0 ] || renice -n "$niceness" -p $$ >/dev/null || die "cannot renice to $niceness"
command -v unshare >/dev/null || die "needs 'unshare' (util-linux)"
bin="$build/bin"
for exe in camera_node tracker_node fusion_node alarm_node panoptes panoptes_site; do
  [ -x "$bin/$exe" ] || die "$bin/$exe not found: build first, or give --build-dir"
done
out=${out:-$build/lab}

prefix=panlab
switch=$prefix-switch
hosts=(camhost1 camhost2 trackhost corehost)
declare -A addr=([camhost1]=10.77.0.11 [camhost2]=10.77.0.12 [trackhost]=10.77.0.21 [corehost]=10.77.0.31)
peers=$(IFS=,; for h in "${hosts[@]}"; do printf '%s,' "${addr[$h]}"; done)
peers=${peers%,}

fault_host=() fault_at=() fault_for=()
for f in "${faults[@]}"; do
  IFS=: read -r fh fa ff <<<"$f"
  [ -n "${addr[$fh]-}" ] || die "--link-fault '$f': unknown host '$fh' (${hosts[*]})"
  [[ $fa =~ ^[0-9]+(\.[0-9]+)?$ && $ff =~ ^[0-9]+(\.[0-9]+)?$ ]] || die "--link-fault '$f': expected HOST:AT:FOR in seconds"
  fault_host+=("$fh") fault_at+=("$fa") fault_for+=("$ff")
done

# One lab at a time: the namespace names are fixed, so a second run would
# tear down the first one's hosts.
exec 9>/run/panoptes-lab.lock
flock -w 120 9 || die "another deploy/lab.sh is still running (lock /run/panoptes-lab.lock)"

lab_namespaces() { ip netns list 2>/dev/null | awk '{print $1}' | grep "^$prefix-"; }
# Stops every process in the lab's namespaces (only this script starts
# processes there), then deletes the namespaces; their links go with them.
teardown() {
  local ns p left
  for ns in $(lab_namespaces); do
    for p in $(ip netns pids "$ns" 2>/dev/null); do kill -TERM "$p" 2>/dev/null; done
  done
  for _ in $(seq 50); do
    left=0
    for ns in $(lab_namespaces); do [ -n "$(ip netns pids "$ns" 2>/dev/null)" ] && left=1; done
    [ $left -eq 0 ] && break
    sleep 0.1
  done
  for ns in $(lab_namespaces); do
    for p in $(ip netns pids "$ns" 2>/dev/null); do kill -KILL "$p" 2>/dev/null; done
  done
  for ns in $(lab_namespaces); do ip netns del "$ns" 2>/dev/null; done
}

stale=$(lab_namespaces | tr '\n' ' ')
if [ -n "$stale" ]; then
  say "removing a stale lab: $stale"
  teardown
fi

mkdir -p "$out" || die "cannot write --out '$out'"
# Only what an earlier run wrote there goes.
rm -rf "$out/logs" "$out/dds"
rm -f "$out"/{site.pbtxt,start_ns,record.jsonl,status.jsonl,alarms.jsonl,faults.jsonl,links.tsv,nodes.tsv,monitor.txt,multicast.tsv} "$out"/cam*.mot.txt
mkdir -p "$out/logs" "$out/dds" || die "cannot write --out '$out'"
pids=() names=() node_hosts=()
finished=0
cleanup() {
  local rc=$?
  trap - EXIT INT TERM
  if [ $finished -eq 0 ]; then
    say "stopping the lab (interrupted, or a step failed)"
  fi
  teardown
  if [ -n "$(lab_namespaces)" ]; then
    echo "lab.sh: namespaces left after teardown: $(lab_namespaces | tr '\n' ' ')" >&2
    rc=1
  else
    say "lab removed: no namespace or link left"
  fi
  exit $rc
}
trap cleanup EXIT
trap 'exit 130' INT TERM

in_ns() { local ns=$1; shift; ip netns exec "$ns" "$@"; }

# --- The network: a switch namespace holding the bridge, one namespace per
# host with a veth into the bridge. Nothing is created in the root
# namespace; no host has a default route; IPv6 is off, so nothing but the
# addresses below exists.
say "building the lab: ${hosts[*]} on a bridge in $switch (10.77.0.0/24)"
ip netns add "$switch" || exit 1
in_ns "$switch" sysctl -qw net.ipv6.conf.all.disable_ipv6=1 net.ipv6.conf.default.disable_ipv6=1
ip -n "$switch" link add br0 type bridge || exit 1
ip -n "$switch" link set br0 up
for h in "${hosts[@]}"; do
  ns=$prefix-$h
  ip netns add "$ns" || exit 1
  in_ns "$ns" sysctl -qw net.ipv6.conf.all.disable_ipv6=1 net.ipv6.conf.default.disable_ipv6=1
  ip -n "$ns" link set lo up
  # The veth is made inside the switch namespace, its other end moved
  # straight into the host's: it never exists in the root namespace.
  ip -n "$switch" link add "l-$h" type veth peer name eth0 netns "$ns" || exit 1
  ip -n "$switch" link set "l-$h" master br0
  ip -n "$switch" link set "l-$h" up
  ip -n "$ns" addr add "${addr[$h]}/24" dev eth0
  ip -n "$ns" link set eth0 up
done
# Counters of a host's link, through netlink (no process in the namespace).
link_stats() {  # HOST -> "rx_bytes rx_packets tx_bytes tx_packets"
  ip -n "$prefix-$1" -s -o link show eth0 | sed 's/\\/\n/g' |
    awk '/RX:/ {getline; rb = $1; rp = $2} /TX:/ {getline; tb = $1; tp = $2} END {print rb, rp, tb, tp}'
}
rx_packets() { link_stats "$1" | awk '{print $2}'; }
link_bytes() { link_stats "$1" | awk '{print $1, $3}'; }  # HOST -> "rx tx"
# Every host reaches corehost and back (so every port of the bridge
# forwards): a datagram from h shows up at o.
for h in "${hosts[@]}"; do
  for o in "${hosts[@]}"; do
    [ "$h" = "$o" ] && continue
    [ "$h" = corehost ] || [ "$o" = corehost ] || continue
    ok=0
    for _ in $(seq 20); do
      before=$(rx_packets "$o")
      in_ns "$prefix-$h" bash -c "echo lab > /dev/udp/${addr[$o]}/9" 2>/dev/null
      sleep 0.05
      [ "$(rx_packets "$o")" -gt "$before" ] && { ok=1; break; }
    done
    [ $ok -eq 1 ] || { echo "lab.sh: $h cannot reach $o (${addr[$o]})" >&2; exit 1; }
  done
done
say "hosts reach each other"
rmem=$(cat /proc/sys/net/core/rmem_max)
[ "$rmem" -ge 4194304 ] || say "warning: net.core.rmem_max is $rmem; the profiles ask for 4 MB socket buffers (frames may be lost)"

# --- DDS profiles, rendered per host from the committed templates.
dds="$root/deploy/dds"
render() { "$dds/render-profile.sh" "$@" || exit 1; }
if [ "$discovery" = unicast ]; then
  render "$dds/cyclonedds-unicast.xml" --peers "$peers" >"$out/dds/cyclonedds.xml"
  for h in "${hosts[@]}"; do
    render "$dds/fastdds-unicast.xml" --address "${addr[$h]}" --peers "$peers" >"$out/dds/fastdds-$h.xml"
  done
  camera_dds=cyclonedds
else
  for h in "${hosts[@]}"; do
    render "$dds/fastdds-discovery-server.xml" --address "${addr[$h]}" --server "${addr[corehost]}" >"$out/dds/fastdds-$h.xml"
  done
  camera_dds=fastdds
fi

# --- The site: frame 0 of the scenario is captured 10 s from now on every
# camera: time for the nodes to start and discover each other (up to 6 s on
# a loaded machine; a camera that starts late bursts to catch up and puts
# the cameras out of step for a while).
start_ns=$(( $(date +%s%N) + 10000000000 ))
echo "$start_ns" >"$out/start_ns"
"$bin/panoptes_site" --standard --out "$out/site.pbtxt" --start-ns "$start_ns" --sink-jsonl "$out/alarms.jsonl" \
  >"$out/logs/panoptes_site.log" 2>&1 || { cat "$out/logs/panoptes_site.log" >&2; exit 1; }
cameras=$("$bin/panoptes" config cameras "$out/site.pbtxt") || exit 1
say "site written"

export PANOPTES_PARTITION="lab-$$"
export PANOPTES_DOMAIN="${PANOPTES_DOMAIN:-0}"
# run_on HOST NAME COMMAND...: starts COMMAND in HOST's namespace, with the
# host's name (its own UTS namespace: the node's status says which host it
# runs on), address and profiles; output to logs/NAME.log.
run_on() {
  local h=$1 name=$2; shift 2
  ip netns exec "$prefix-$h" env PANOPTES_DDS_ADDRESS="${addr[$h]}" \
    PANOPTES_FASTDDS_PROFILE="$out/dds/fastdds-$h.xml" PANOPTES_CYCLONEDDS_PROFILE="$out/dds/cyclonedds.xml" \
    unshare --uts sh -c 'hostname "$0" && exec "$@"' "$h" "$@" >"$out/logs/$name.log" 2>&1 &
  pids+=($!) names+=("$name") node_hosts+=("$h")
}
site=(--config "$out/site.pbtxt")
say "discovery: $discovery; cameras on $camera_dds, trackers, fusion and alarms on fastdds"
if [ "$discovery" = server ]; then
  render "$dds/fastdds-discovery-server-server.xml" --server "${addr[corehost]}" >"$out/dds/fastdds-discovery-server.xml"
  run_on corehost discovery-server fast-discovery-server -x "$out/dds/fastdds-discovery-server.xml"
  sleep 0.5
fi
nodes=0
run_on corehost fusion "$bin/fusion_node" "${site[@]}" --dds fastdds; nodes=$((nodes + 1))
run_on corehost alarm "$bin/alarm_node" "${site[@]}" --dds fastdds; nodes=$((nodes + 1))
i=0
for cam in $cameras; do
  camhost=camhost$(( i / 2 + 1 )); i=$((i + 1))
  run_on trackhost "tracker-$cam" "$bin/tracker_node" "${site[@]}" --camera "$cam" --dds fastdds --mot "$out/$cam.mot.txt"
  run_on "$camhost" "camera-$cam" "$bin/camera_node" "${site[@]}" --camera "$cam" --dds "$camera_dds"
  nodes=$((nodes + 2))
done
n_nodes=${#pids[@]}
say "nodes launched"

# --- Observers on corehost: every status to status.jsonl, and the monitor.
# Both stop at a fixed time, 1 s after the window (SIGINT: a clean stop),
# however long they took to start.
end_ns=$(( start_ns + seconds * 1000000000 ))
ip netns exec "$prefix-corehost" env PANOPTES_FASTDDS_PROFILE="$out/dds/fastdds-corehost.xml" \
  "$bin/panoptes" topic echo status --dds fastdds >"$out/status.jsonl" 2>"$out/logs/status-echo.log" &
observer=$!
ip netns exec "$prefix-corehost" env PANOPTES_FASTDDS_PROFILE="$out/dds/fastdds-corehost.xml" \
  "$bin/panoptes" monitor --dds fastdds --expect-nodes "$nodes" --record "$out/record.jsonl" \
  >"$out/monitor.txt" 2>"$out/logs/monitor.log" &
monitor=$!
tail -n +1 -f --pid="$monitor" "$out/monitor.txt" &
say "observers launched"
declare -A bytes0
for h in "${hosts[@]}"; do bytes0[$h]=$(link_bytes "$h"); done
t0=$(date +%s%N)
sleep_until() {  # ns since the epoch
  local now
  now=$(date +%s%N)
  [ "$1" -gt "$now" ] && sleep "$(awk -v d=$(($1 - now)) 'BEGIN{printf "%.3f", d / 1e9}')"
}

# --- Link faults, at their times after frame 0.
: >"$out/faults.jsonl"
for k in "${!fault_host[@]}"; do
  fh=${fault_host[$k]}
  # (%.0f: mawk's %d stops at 2^31)
  down_at=$(( start_ns + $(awk -v s="${fault_at[$k]}" 'BEGIN{printf "%.0f", s * 1e9}') ))
  sleep_until "$down_at"
  # The switch's port goes down, as when a cable is cut: the host loses its
  # carrier and its packets are dropped. (Downing the host's own eth0
  # instead makes every send fail, and Cyclone DDS logs each failed write:
  # ~12,000 lines a second per camera.)
  ip -n "$switch" link set "l-$fh" down
  down_ns=$(date +%s%N)
  up_at=$(( down_ns + $(awk -v s="${fault_for[$k]}" 'BEGIN{printf "%.0f", s * 1e9}') ))
  say "link fault: $fh (${addr[$fh]}) down"
  sleep_until "$up_at"
  ip -n "$switch" link set "l-$fh" up
  up_ns=$(date +%s%N)
  say "link fault: $fh (${addr[$fh]}) up again after $(( (up_ns - down_ns) / 1000000 )) ms"
  printf '{"host":"%s","down_ns":%s,"up_ns":%s}\n' "$fh" "$down_ns" "$up_ns" >>"$out/faults.jsonl"
done

say "nodes started; frame 0 of the scenario is at +$(( (start_ns - t_start) / 1000000000 )) s"
sleep_until $((end_ns + 1000000000))
kill -INT "$monitor" "$observer" 2>/dev/null
for _ in $(seq 50); do kill -0 "$monitor" 2>/dev/null || kill -0 "$observer" 2>/dev/null || break; sleep 0.1; done
kill -KILL "$monitor" "$observer" 2>/dev/null
wait "$monitor" "$observer" 2>/dev/null
t1=$(date +%s%N)
# Multicast groups joined on each host's link while the nodes ran (none
# with the unicast and discovery-server profiles).
for h in "${hosts[@]}"; do
  printf '%s\t%s\n' "$h" "$(ip -n "$prefix-$h" maddr show dev eth0 | awk '$1 == "inet" {print $2}' | grep -v '^224\.0\.0\.1$' | tr '\n' ' ')"
done >"$out/multicast.tsv"

# --- What each link carried (frames are 921,600 bytes at 15 fps per camera).
printf 'host\taddress\trx_bytes\ttx_bytes\trx_MBps\ttx_MBps\n' >"$out/links.tsv"
for h in "${hosts[@]}"; do
  read -r rx0 tx0 <<<"${bytes0[$h]}"
  read -r rx1 tx1 <<<"$(link_bytes "$h")"
  awk -v h="$h" -v a="${addr[$h]}" -v rx=$((rx1 - rx0)) -v tx=$((tx1 - tx0)) -v d=$((t1 - t0)) \
    'BEGIN{printf "%s\t%s\t%.0f\t%.0f\t%.1f\t%.1f\n", h, a, rx, tx, rx / (d / 1e9) / 1e6, tx / (d / 1e9) / 1e6}' >>"$out/links.tsv"
done
say "traffic per host link over $(( (t1 - t0) / 1000000000 )) s (MB/s):"
awk -F'\t' 'NR > 1 {printf "    %-9s %-11s in %6.1f  out %6.1f\n", $1, $2, $5, $6}' "$out/links.tsv"

# --- Stop the nodes: each must still be running, and exit cleanly.
failed=0
alive=()
for k in "${!pids[@]}"; do
  if kill -0 "${pids[$k]}" 2>/dev/null; then alive[$k]=1; else alive[$k]=0; fi
done
# The nodes stop on SIGTERM, together; the discovery server, which waits
# for Ctrl-C (SIGINT), after them.
stop_one() {  # index: waits up to 10 s for the exit, then kills; sets code
  local k=$1
  for _ in $(seq 100); do kill -0 "${pids[$k]}" 2>/dev/null || break; sleep 0.1; done
  if kill -0 "${pids[$k]}" 2>/dev/null; then
    kill -KILL "${pids[$k]}" 2>/dev/null
    wait "${pids[$k]}" 2>/dev/null
    code=killed
    return
  fi
  wait "${pids[$k]}" 2>/dev/null
  code=$?
}
order=()
for k in "${!pids[@]}"; do
  [ "${names[$k]}" = discovery-server ] && continue
  kill -TERM "${pids[$k]}" 2>/dev/null
  order+=("$k")
done
for k in "${!pids[@]}"; do [ "${names[$k]}" = discovery-server ] && order+=("$k"); done
printf 'node\thost\talive_at_end\texit_code\n' >"$out/nodes.tsv"
for k in "${order[@]}"; do
  [ "${names[$k]}" = discovery-server ] && kill -INT "${pids[$k]}" 2>/dev/null
  stop_one "$k"
  printf '%s\t%s\t%s\t%s\n' "${names[$k]}" "${node_hosts[$k]}" "${alive[$k]}" "$code" >>"$out/nodes.tsv"
  if [ "${alive[$k]}" != 1 ] || [ "$code" != 0 ]; then
    echo "lab.sh: ${names[$k]} on ${node_hosts[$k]}: alive at the end ${alive[$k]}, exit $code (log: $out/logs/${names[$k]}.log)" >&2
    failed=1
  fi
done
say "$n_nodes processes stopped; logs in $out/logs, record in $out/record.jsonl, status in $out/status.jsonl"
finished=1
exit $failed
