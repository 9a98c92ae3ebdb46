#!/bin/bash
# The network rule, proved: run the nodes of both vendors and the operator
# tool inside a network namespace whose only way off loopback is a counted
# trap (a veth pair with both ends inside the namespace, carrying the
# default route), and assert that nothing was sent into it.
#
#   network_trap_test.sh BIN_DIR SECONDS SITE
# Exit 0: nothing left loopback; 1: packets were sent (or setup failed);
# 77: skipped (not root, or no `ip`).
set -uo pipefail
bin=${1:?usage: network_trap_test.sh BIN_DIR [SECONDS]}
secs=${2:-5}
site=${3:?usage: network_trap_test.sh BIN_DIR SECONDS SITE}
if [ "$(id -u)" -ne 0 ] || ! command -v ip >/dev/null; then
  echo "SKIP: needs root and iproute2 to create a network namespace"
  exit 77
fi
ns="panoptes-trap-$$"
logdir=$(mktemp -d)
cleanup() {
  for p in $(ip netns pids "$ns" 2>/dev/null); do kill -9 "$p" 2>/dev/null; done
  ip netns del "$ns" 2>/dev/null
  rm -rf "$logdir"
}
trap cleanup EXIT

in_ns() { ip netns exec "$ns" "$@"; }
tx() { in_ns cat /sys/class/net/trap0/statistics/tx_packets; }

# The namespace: lo, and a veth pair (trap0 <-> trap1) inside it. The
# addresses exist only inside this namespace.
ip netns add "$ns" || { echo "FAIL: cannot create namespace"; exit 1; }
in_ns sysctl -qw net.ipv6.conf.all.disable_ipv6=1 net.ipv6.conf.default.disable_ipv6=1
ip -n "$ns" link set lo up
ip -n "$ns" link add trap0 type veth peer name trap1
ip -n "$ns" link set trap0 up
ip -n "$ns" link set trap1 up
ip -n "$ns" addr add 10.254.0.1/24 dev trap0
ip -n "$ns" route add default dev trap0
# A static neighbour: the probe below is one datagram, with no ARP retries
# that would land in the measured window.
ip -n "$ns" neigh add 10.254.0.2 lladdr 02:00:00:00:00:02 dev trap0
sleep 1

# The trap counts: one datagram to the other end of the pair shows up.
before=$(tx)
in_ns bash -c 'echo probe > /dev/udp/10.254.0.2/9' 2>/dev/null
sleep 0.5
after=$(tx)
if [ "$after" -le "$before" ]; then
  echo "FAIL: the trap does not count (tx_packets $before -> $after)"
  exit 1
fi
echo "trap works: a probe datagram moved tx_packets $before -> $after"

# The nodes, both vendors, with their default (built-in loopback) profiles.
base=$(tx)
common=(--config "$site" --domain 7 --partition trap --log-level info)
in_ns "$bin/camera_node" --camera cam1 --dds fastdds "${common[@]}" >"$logdir/camera.log" 2>&1 &
in_ns "$bin/tracker_node" --camera cam1 --dds cyclonedds "${common[@]}" >"$logdir/tracker.log" 2>&1 &
in_ns "$bin/fusion_node" --dds fastdds "${common[@]}" >"$logdir/fusion.log" 2>&1 &
in_ns "$bin/alarm_node" --dds cyclonedds "${common[@]}" >"$logdir/alarm.log" 2>&1 &
# The operator tool sees them across vendors: proof the nodes really talk.
seen_cy=$(in_ns "$bin/panoptes" topic echo status --count 4 --timeout "$secs" --dds cyclonedds --domain 7 --partition trap 2>/dev/null | grep -o '"node_id":"[a-z0-9-]*"' | sort -u | wc -l)
seen_fa=$(in_ns "$bin/panoptes" topic echo status --count 4 --timeout "$secs" --dds fastdds --domain 7 --partition trap 2>/dev/null | grep -o '"node_id":"[a-z0-9-]*"' | sort -u | wc -l)
in_ns "$bin/panoptes" topic list --wait 1 --domain 7 >/dev/null 2>&1
sleep 1
for p in $(ip netns pids "$ns"); do kill -TERM "$p" 2>/dev/null; done
sleep 1.5
end=$(tx)

echo "status seen by a Cyclone listener from $seen_cy node(s), by a Fast DDS listener from $seen_fa node(s)"
echo "packets sent off loopback while the nodes ran: $((end - base))"
if [ "$seen_cy" -lt 2 ] || [ "$seen_fa" -lt 2 ]; then
  echo "FAIL: the nodes did not talk to each other inside the namespace"
  tail -n 5 "$logdir"/*.log
  exit 1
fi
if [ "$end" -ne "$base" ]; then
  echo "FAIL: $((end - base)) packet(s) tried to leave loopback"
  exit 1
fi
echo "PASS: nothing left loopback"
