#!/bin/bash
# The deployment files agree with the build and with each other:
#   1. docker-compose config accepts deploy/docker-compose.yml, with
#      deploy/.env and without it, and both give the same result (the
#      file's built-in defaults are the .env's values).
#   2. every service's program is a binary of the build (or a known system
#      program), and the Dockerfile's run stage copies each such binary.
#   3. the Dockerfile's build stage installs exactly deploy/setup.sh's
#      packages; its run stage installs the package of every shared library
#      the copied binaries link (or the library is in an essential package).
#   4. the site service's script, run for real: writes a site that checks,
#      whose MQTT sink is the mosquitto service (the alarm node, run with
#      mosquitto on a port set through PANOPTES_MQTT_PORT, connects to it);
#      refuses a camera count that differs from the site's. The camera/tracker replica wrapper, run for
#      real with the real nodes: N replicas take N distinct cameras, one
#      more is refused, a freed camera is taken again, "{camera}" is filled.
#   5. the systemd units verify (systemd-analyze verify, any message is a
#      failure; a parse check where it is missing), run as the dedicated
#      user, start binaries of the build, and every variable they use is
#      in deploy/systemd/panoptes.env.
#   deploy_files_test.sh SOURCE_DIR BIN_DIR
set -uo pipefail
src=${1:?source dir}
bin=$(cd "${2:?bin dir}" && pwd) || exit 1
compose="$src/deploy/docker-compose.yml"
dockerfile="$src/deploy/Dockerfile"
units="$src/deploy/systemd"
failures=0
fail() { echo "FAIL: $*" >&2; failures=$((failures + 1)); }
ok() { echo "ok: $*"; }

for tool in docker-compose python3; do
  command -v "$tool" >/dev/null || { echo "FAIL: $tool is missing: run deploy/setup.sh (it installs docker-compose)" >&2; exit 1; }
done
python3 -c 'import yaml' 2>/dev/null || { echo "FAIL: python3-yaml is missing: run deploy/setup.sh" >&2; exit 1; }
for b in camera_node tracker_node fusion_node alarm_node panoptes panoptes_site; do
  [ -x "$bin/$b" ] || { echo "FAIL: $bin/$b is not built" >&2; exit 1; }
done

tmp=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null; done
  rm -rf "$tmp"
}
trap cleanup EXIT

# ------------------------------------------------------------ 1. compose config
# A clean environment: a PANOPTES_* exported by the caller would change the result.
dc() { env -i PATH="$PATH" HOME="$tmp" docker-compose -f "$compose" "$@"; }
: >"$tmp/empty.env"
if dc config >"$tmp/config.yml" 2>"$tmp/config.err" && ! [ -s "$tmp/config.err" ]; then
  ok "docker-compose config (deploy/.env)"
else
  fail "docker-compose config with deploy/.env:"; cat "$tmp/config.err" >&2
fi
if dc --env-file "$tmp/empty.env" config >"$tmp/config-defaults.yml" 2>"$tmp/config.err" && ! [ -s "$tmp/config.err" ]; then
  ok "docker-compose config (built-in defaults, no env file)"
else
  fail "docker-compose config without an env file:"; cat "$tmp/config.err" >&2
fi
if diff -u "$tmp/config-defaults.yml" "$tmp/config.yml" >"$tmp/defaults.diff"; then
  ok "deploy/.env and the compose file's defaults agree"
else
  fail "deploy/.env and the defaults in docker-compose.yml differ (- defaults, + .env):"; cat "$tmp/defaults.diff" >&2
fi
[ -s "$tmp/config.yml" ] || { echo "FAIL: no compose config to check further" >&2; exit 1; }

# One pass over the config (python starts slowly on a busy machine): for
# each service, into $tmp/svc/NAME/: programs (the entrypoint's program or
# the command's; for a shell, also the Panoptes programs its script runs and
# the command it execs), env (NAME=VALUE lines), command (one argument a
# line), entrypoint.N and command.N (each argument as is), network, target,
# port (of -p).
python3 - "$tmp/config.yml" "$tmp/svc" <<'EOF' || fail "cannot read the services of the compose config"
import os, re, sys, yaml
services = yaml.safe_load(open(sys.argv[1]))["services"]
for name, s in services.items():
    d = os.path.join(sys.argv[2], name)
    os.makedirs(d)
    def write(file, text):
        with open(os.path.join(d, file), "w") as f: f.write(text)
    entry = s.get("entrypoint") or []
    command = s.get("command") or []
    if isinstance(entry, str): entry = entry.split()
    if isinstance(command, str): command = command.split()
    for field, values in (("entrypoint", entry), ("command", command)):
        for i, v in enumerate(values): write(f"{field}.{i}", str(v))
    write("command", "".join(f"{a}\n" for a in command))
    write("env", "".join(f"{k}={v}\n" for k, v in (s.get("environment") or {}).items()))
    write("network", str(s.get("network_mode", "")))
    write("target", str((s.get("build") or {}).get("target", "")))
    if "-p" in command: write("port", str(command[command.index("-p") + 1]))
    argv = entry + command
    programs = []
    if argv:
        programs.append(argv[0])
        if argv[0] in ("sh", "/bin/sh", "bash", "/bin/bash"):
            script = next((a for a in argv[1:] if "\n" in a or " " in a), "")
            programs += sorted(set(re.findall(r"(?<![\w/.-])(panoptes\w*|\w+_node)(?![\w.-])", script)))
            rest = argv[argv.index(script) + 1:] if script in argv else []
            # The script's $0 is a label; what follows is the command it execs.
            if len(rest) > 1: programs.append(rest[1])
    write("programs", "".join(f"{p}\n" for p in programs) or "-\n")
EOF
for d in "$tmp"/svc/*/; do
  while read -r p; do echo "$(basename "$d") $p"; done <"$d/programs"
done >"$tmp/programs"
# Built programs the run stage copies: COPY --from=build ... lines.
run_stage() { awk '/^FROM /{stage=$NF} stage=="run"' "$dockerfile"; }
copied=$(run_stage | sed -e ':a' -e '/\\$/N; s/\\\n//; ta' | awk '/^COPY --from=build/{for (i=3; i<NF; i++) print $i}' | xargs -n1 basename 2>/dev/null | sort -u)
[ -n "$copied" ] || fail "Dockerfile: the run stage copies no binary from the build stage"
system_programs=" sh /bin/sh mosquitto flock sed "
while read -r service program; do
  [ "$program" = "-" ] && { fail "service $service has neither entrypoint nor command"; continue; }
  base=$(basename "$program")
  if [ -x "$bin/$base" ]; then
    if grep -qx "$base" <<<"$copied"; then ok "service $service: $base is built and copied into the image"
    else fail "service $service runs $base, which the Dockerfile's run stage does not copy from the build"; fi
  elif [[ $system_programs == *" $program "* ]]; then
    ok "service $service: $program (system program)"
  else
    fail "service $service runs '$program': not in the build output $bin, nor a known system program"
  fi
done <"$tmp/programs"
for c in $copied; do
  [ -x "$bin/$c" ] || fail "Dockerfile copies $c from the build, but the build makes no $bin/$c"
done
# mosquitto comes from Debian's package in the stage the service builds.
mq_target=$(cat "$tmp/svc/mosquitto/target" 2>/dev/null)
if awk -v t="$mq_target" '/^FROM /{stage=$NF} stage==t' "$dockerfile" | grep -q 'apt-get install.*mosquitto\|^ *mosquitto'; then
  ok "mosquitto service: Dockerfile stage '$mq_target' installs mosquitto"
else
  fail "mosquitto service builds Dockerfile stage '$mq_target', which does not install mosquitto"
fi

# ------------------------------------------------------------ 3. packages
# The words of a stage's apt-get install command(s), flags left out.
stage_packages() {
  awk -v t="$1" '/^FROM /{stage=$NF} stage==t' "$dockerfile" | sed -e ':a' -e '/\\$/N; s/\\\n//; ta' |
    grep 'apt-get install' | sed -e 's/.*apt-get install//' -e 's/&&.*//' | tr ' ' '\n' | grep -v '^-' | grep -v '^$' | sort -u
}
setup_packages=$(bash -c 'source <(sed -n "/^packages=(/,/^)/p" "$1"); printf "%s\n" "${packages[@]}"' _ "$src/deploy/setup.sh" | sort -u)
build_packages=$(stage_packages build)
[ -n "$setup_packages" ] || fail "deploy/setup.sh: no packages=( ... ) list found"
if [ "$setup_packages" = "$build_packages" ]; then
  ok "Dockerfile build stage installs deploy/setup.sh's $(wc -l <<<"$setup_packages") packages"
else
  fail "Dockerfile build stage and deploy/setup.sh install different packages (< setup.sh, > Dockerfile):"
  diff <(echo "$setup_packages") <(echo "$build_packages") >&2
fi
run_packages=$(stage_packages run)
# NEEDED libraries of each copied binary, resolved by ldd, then their
# packages in one dpkg -S. Every one must be named in the run stage.
: >"$tmp/libs"
for c in $copied; do
  [ -x "$bin/$c" ] || continue
  ldd_out=$(ldd "$bin/$c")
  for lib in $(readelf -d "$bin/$c" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p'); do
    path=$(awk -v l="$lib" '$1==l && $2=="=>" {print $3; exit}' <<<"$ldd_out")
    [ -n "$path" ] || { fail "$c needs $lib, which ldd does not resolve"; continue; }
    echo "$(readlink -f "$path") $c" >>"$tmp/libs"
  done
done
declare -A lib_package=()
declare -A owner=()
while IFS= read -r line; do owner[${line#*: }]=${line%%:*}; done < <(dpkg -S $(cut -d' ' -f1 "$tmp/libs" | sort -u | sed 'p; s|^/usr/|/|') 2>/dev/null)
while read -r path c; do
  pkg=${owner[$path]:-${owner[${path#/usr}]:-}}  # /usr/lib or /lib (merged /usr)
  [ -n "$pkg" ] || { fail "$c links $path, which no Debian package owns (dpkg -S)"; continue; }
  lib_package[$pkg]+=" $c"
done <"$tmp/libs"
for pkg in "${!lib_package[@]}"; do
  grep -qx "$pkg" <<<"$run_packages" ||
    fail "the run stage does not install $pkg, whose library$(tr ' ' '\n' <<<"${lib_package[$pkg]}" | sort -u | tr '\n' ' ')links it"
done
[ ${#lib_package[@]} -gt 0 ] && ok "run stage: installs the package of every linked library (${#lib_package[@]} packages)"

# ------------------------------------------------------------ 4. the scripts, run
# A service's shell script as the container runs it: compose's $$ is $, and
# the container's /data is a folder here.
mkdir -p "$tmp/data" "$tmp/claims"
script_of() {  # service, field (entrypoint or command), index
  sed -e 's/\$\$/$/g' -e "s|/data/|$tmp/data/|g" "$tmp/svc/$1/$2.$3"
}
env_of() {  # service: its environment as NAME=VALUE lines
  cat "$tmp/svc/$1/env"
}
command_of() {  # service: its command, one argument a line, /data moved here
  sed -e "s|^/data/|$tmp/data/|" "$tmp/svc/$1/command"
}
site_env() { mapfile -t e < <(env_of site | sed -e "s|=/data/|=$tmp/data/|"); }
site_env
site_script=$(script_of site command 0)
site_file="$tmp/data/site.pbtxt"
ncams=$(env_of site | sed -n 's/^PANOPTES_CAMERAS=//p')
if env -i PATH="$bin:$PATH" "${e[@]}" sh -euc "$site_script" >"$tmp/site.log" 2>&1; then
  ok "site service: $(tail -1 "$tmp/site.log")"
else
  fail "site service script failed:"; cat "$tmp/site.log" >&2
fi
mq_port=$(cat "$tmp/svc/mosquitto/port" 2>/dev/null)
mq_net=$(cat "$tmp/svc/mosquitto/network" 2>/dev/null)
alarm_net=$(cat "$tmp/svc/alarm/network" 2>/dev/null)
if [ -s "$site_file" ] && "$bin/panoptes" config check "$site_file" >/dev/null 2>&1; then
  sink=$(tr '\n' ' ' <"$site_file" | grep -o 'mqtt {[^}]*}')
  if [[ $sink == *'host: "127.0.0.1"'* && $sink == *"port: $mq_port "* && $mq_net == host && $alarm_net == host ]]; then
    ok "the site's MQTT sink ($sink) is the mosquitto service (host network, -p $mq_port)"
  else
    fail "the site's MQTT sink '$sink' is not the mosquitto service (port $mq_port, networks: mosquitto '$mq_net', alarm '$alarm_net')"
  fi
else
  fail "the site service wrote no site that checks ($site_file)"
fi
site_cameras=$("$bin/panoptes" config cameras "$site_file" 2>/dev/null | tr '\n' ' ')
[ "$(wc -w <<<"$site_cameras")" = "$ncams" ] ||
  fail "PANOPTES_CAMERAS=$ncams but the standard site has cameras: $site_cameras"
wrong=$((ncams - 1))
if env -i PATH="$bin:$PATH" "${e[@]/#PANOPTES_CAMERAS=*/PANOPTES_CAMERAS=$wrong}" sh -euc "$site_script" >"$tmp/site-wrong.log" 2>&1; then
  fail "site service accepted PANOPTES_CAMERAS=$wrong for a site of $ncams cameras"
elif grep -q "PANOPTES_CAMERAS=$ncams" "$tmp/site-wrong.log"; then
  ok "site service refuses PANOPTES_CAMERAS=$wrong: $(tail -1 "$tmp/site-wrong.log")"
else
  fail "site service refused PANOPTES_CAMERAS=$wrong without naming the fix:"; cat "$tmp/site-wrong.log" >&2
fi

partition="deploy-test-$$"  # the nodes run below: their own DDS partition

# The alarm node of the compose file reaches the mosquitto service: both
# follow PANOPTES_MQTT_PORT (set here to a free port), run for real.
mq_test_port=$((20000 + $$ % 20000))
while ss -ltn 2>/dev/null | grep -q ":$mq_test_port "; do mq_test_port=$((mq_test_port + 1)); done
mkdir -p "$tmp/mq/data"
env -i PATH="$PATH" HOME="$tmp" PANOPTES_MQTT_PORT="$mq_test_port" docker-compose -f "$compose" config >"$tmp/mq/config.yml" 2>"$tmp/mq/config.err" ||
  fail "docker-compose config with PANOPTES_MQTT_PORT=$mq_test_port: $(cat "$tmp/mq/config.err")"
python3 - "$tmp/mq/config.yml" "$tmp/mq" <<'EOF' || fail "cannot read the mosquitto and alarm services"
import sys, yaml
s = yaml.safe_load(open(sys.argv[1]))["services"]
d = sys.argv[2]
def lines(name, items): open(f"{d}/{name}", "w").write("".join(f"{x}\n" for x in items))
lines("mosquitto.argv", s["mosquitto"]["command"])
lines("alarm.argv", s["alarm"]["command"])
lines("alarm.env", [f"{k}={v}" for k, v in s["alarm"]["environment"].items()])
lines("site.env", [f"{k}={v}" for k, v in s["site"]["environment"].items()])
EOF
mapfile -t e < <(sed -e "s|=/data/|=$tmp/mq/data/|" "$tmp/mq/site.env")
env -i PATH="$bin:$PATH" "${e[@]}" sh -euc "$site_script" >"$tmp/mq/site.log" 2>&1 || { fail "site service (MQTT port $mq_test_port):"; cat "$tmp/mq/site.log" >&2; }
mapfile -t mq_argv <"$tmp/mq/mosquitto.argv"
mapfile -t alarm_argv < <(sed -e "s|^/data/|$tmp/mq/data/|" "$tmp/mq/alarm.argv")
mapfile -t alarm_env < <(sed -e "s|^PANOPTES_PARTITION=.*|PANOPTES_PARTITION=$partition|" \
  -e "s|^PANOPTES_DOMAIN=.*|PANOPTES_DOMAIN=${PANOPTES_TEST_DOMAIN:-42}|" "$tmp/mq/alarm.env")
if [[ " ${mq_argv[*]} " == *" $mq_test_port "* ]] && command -v "${mq_argv[0]}" >/dev/null; then
  "${mq_argv[@]}" >"$tmp/mq/mosquitto.log" 2>&1 &
  pids+=($!)
  for i in $(seq 50); do ss -ltn | grep -q "127.0.0.1:$mq_test_port " && break; sleep 0.1; done
  env -i PATH="$bin:$PATH" HOME="$tmp" "${alarm_env[@]}" "${alarm_argv[@]}" >"$tmp/mq/alarm.log" 2>&1 &
  pids+=($!)
  for i in $(seq 200); do grep -q "as panoptes-alarm" "$tmp/mq/mosquitto.log" && break; sleep 0.1; done
  if grep -q "New client connected from 127.0.0.1.* as panoptes-alarm" "$tmp/mq/mosquitto.log"; then
    ok "the alarm service's MQTT sink connects to the mosquitto service (port $mq_test_port): $(grep -o 'New client connected.*' "$tmp/mq/mosquitto.log" | head -1)"
  else
    fail "the alarm service did not connect to the mosquitto service on port $mq_test_port within 20 s:"
    cat "$tmp/mq/mosquitto.log" "$tmp/mq/alarm.log" >&2
  fi
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null; done
  pids=()
else
  fail "the mosquitto service's command '${mq_argv[*]}' does not follow PANOPTES_MQTT_PORT=$mq_test_port, or ${mq_argv[0]} is missing (deploy/setup.sh installs mosquitto)"
fi

# The replica wrapper with the real nodes, on the built-in loopback profile,
# in a partition of its own.
start_replica() {  # service, log: starts one replica in the background
  local service=$1 log=$2 wrapper envs args
  wrapper=$(script_of "$service" entrypoint 2)
  mapfile -t envs < <(env_of "$service" | sed -e "s|^PANOPTES_CLAIMS=.*|PANOPTES_CLAIMS=$tmp/claims|" \
    -e "s|^PANOPTES_SITE=.*|PANOPTES_SITE=$site_file|" -e "s|^PANOPTES_PARTITION=.*|PANOPTES_PARTITION=$partition|" \
    -e "s|^PANOPTES_DOMAIN=.*|PANOPTES_DOMAIN=${PANOPTES_TEST_DOMAIN:-42}|")
  mapfile -t args < <(command_of "$service" | sed -e "s|^/data/site.pbtxt$|$site_file|")
  env -i PATH="$bin:$PATH" HOME="$tmp" "${envs[@]}" sh -euc "$wrapper" per-camera "${args[@]}" >"$log" 2>&1 &
  pids+=($!)
}
cmdline() { tr '\0' ' ' <"/proc/$1/cmdline" 2>/dev/null; }
exec_of() {  # pid, program: its command line once it has exec'd the program (10 s at most)
  local i
  for i in $(seq 100); do
    [[ $(cmdline "$1") == "$2 "* ]] && break
    kill -0 "$1" 2>/dev/null || break
    sleep 0.1
  done
  cmdline "$1"
}
declare -A replica_camera=()
wait_claimed() {  # pid, log: the camera it took, or "" once it exited / 10 s passed
  local i cam
  for i in $(seq 100); do
    cam=$(sed -n 's/^[a-z]* replica: camera //p' "$2" | head -1)
    [ -n "$cam" ] && { echo "$cam"; return; }
    kill -0 "$1" 2>/dev/null || return
    sleep 0.1
  done
}
for i in $(seq "$ncams"); do start_replica camera "$tmp/camera-$i.log"; done
taken=()
for i in $(seq "$ncams"); do
  pid=${pids[$((i - 1))]}
  cam=$(wait_claimed "$pid" "$tmp/camera-$i.log")
  if [ -z "$cam" ]; then fail "camera replica $i took no camera:"; cat "$tmp/camera-$i.log" >&2; continue; fi
  replica_camera[$pid]=$cam
  taken+=("$cam")
  line=$(exec_of "$pid" camera_node)
  [[ $line == "camera_node "*"--camera $cam "* || $line == "camera_node "*"--camera $cam" ]] ||
    fail "camera replica $i (camera $cam) runs '$line'"
done
distinct=$(printf '%s\n' "${taken[@]}" | sort -u | tr '\n' ' ')
if [ "$(wc -w <<<"$distinct")" = "$ncams" ] && [ "$distinct" = "$(tr ' ' '\n' <<<"$site_cameras" | grep . | sort | tr '\n' ' ')" ]; then
  ok "$ncams camera replicas took the site's $ncams cameras: $distinct"
else
  fail "camera replicas took '${taken[*]}', not each of the site's cameras ($site_cameras) once"
fi
# The service's environment (vendor, empty profile: the built-in one) is
# what the node ran with: each joined the bus and started. Each replica is
# checked while it still runs, before the test stops any of them: the first
# is stopped below, and on a slow machine it could be stopped before its
# node had logged "started" (bounded wait: 15 s a replica).
started() {  # log, vendor
  local i
  for i in $(seq 150); do
    grep -q "joined DDS domain .* with $2" "$1" && grep -q "\] started$" "$1" && return 0
    sleep 0.1
  done
  return 1
}
camera_vendor=$(sed -n 's/^PANOPTES_DDS=//p' "$tmp/svc/camera/env")
tracker_vendor=$(sed -n 's/^PANOPTES_DDS=//p' "$tmp/svc/tracker/env")
not_started=0
for i in $(seq "$ncams"); do
  started "$tmp/camera-$i.log" "$camera_vendor" ||
    { fail "camera replica $i did not start on $camera_vendor:"; cat "$tmp/camera-$i.log" >&2; not_started=1; }
done
start_replica camera "$tmp/camera-extra.log"
extra=${pids[-1]}
for i in $(seq 100); do kill -0 "$extra" 2>/dev/null || break; sleep 0.1; done
if kill -0 "$extra" 2>/dev/null; then
  fail "a camera replica beyond the site's cameras is still running: $(cmdline "$extra")"
else
  wait "$extra"; rc=$?
  if [ "$rc" = 2 ] && grep -q "every camera of .* is taken" "$tmp/camera-extra.log"; then
    ok "one replica more than cameras exits 2: $(tail -1 "$tmp/camera-extra.log")"
  else
    fail "the extra camera replica exited $rc:"; cat "$tmp/camera-extra.log" >&2
  fi
fi
# A replica that stops frees its camera; a new replica (a restart) takes it.
first=${pids[0]}
freed=${replica_camera[$first]:-}
kill -TERM "$first" 2>/dev/null; wait "$first" 2>/dev/null
start_replica camera "$tmp/camera-restart.log"
again=$(wait_claimed "${pids[-1]}" "$tmp/camera-restart.log")
if [ -n "$freed" ] && [ "$again" = "$freed" ]; then
  ok "a restarted camera replica takes the freed camera $freed"
else
  fail "after the replica of '$freed' stopped, a new replica took '$again':"; cat "$tmp/camera-restart.log" >&2
fi
# A tracker replica fills "{camera}" in its output paths.
start_replica tracker "$tmp/tracker.log"
tpid=${pids[-1]}
tcam=$(wait_claimed "$tpid" "$tmp/tracker.log")
line=$(exec_of "$tpid" tracker_node)
if [ -n "$tcam" ] && [[ $line == "tracker_node "*"$tmp/data/$tcam.rec"*"$tmp/data/$tcam.mot.txt"*"--camera $tcam"* ]] && [[ $line != *"{camera}"* ]]; then
  ok "tracker replica took $tcam and runs: ${line//$tmp/TMP}"
else
  fail "tracker replica (camera '$tcam') runs '$line':"; cat "$tmp/tracker.log" >&2
fi
started "$tmp/camera-restart.log" "$camera_vendor" ||
  { fail "the restarted camera replica did not start on $camera_vendor:"; cat "$tmp/camera-restart.log" >&2; not_started=1; }
started "$tmp/tracker.log" "$tracker_vendor" ||
  { fail "tracker replica did not start on $tracker_vendor:"; cat "$tmp/tracker.log" >&2; not_started=1; }
[ "$not_started" = 0 ] && ok "the replicas' nodes started (cameras on $camera_vendor, tracker on $tracker_vendor)"
# Stop them as docker would (SIGTERM).
for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null; done
for p in "${pids[@]}"; do
  for i in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
  kill -0 "$p" 2>/dev/null && fail "replica $p ($(cmdline "$p")) still runs 5 s after SIGTERM"
done
pids=()

# ------------------------------------------------------------ 5. systemd units
unit_files=("$units"/*.service "$units"/*.target)
[ -e "${unit_files[0]}" ] || fail "no systemd units in $units"
mkdir -p "$tmp/units"
env_file="$units/panoptes.env"
[ -r "$env_file" ] || fail "deploy/systemd/panoptes.env is missing"
grep -q '^u panoptes ' "$units/panoptes.sysusers" 2>/dev/null || fail "deploy/systemd/panoptes.sysusers does not create the user panoptes"
instances=()
for f in "${unit_files[@]}"; do
  name=$(basename "$f")
  # ExecStart binaries of the build are installed in /usr/local/bin: verify
  # against the build's own.
  sed -e "s|/usr/local/bin/|$bin/|g" "$f" >"$tmp/units/$name"
  case "$name" in *@.service) instances+=("${name%@.service}@cam1.service") ;; *) instances+=("$name") ;; esac
  [[ $name == *.service ]] || continue
  exec_start=$(sed -n 's/^ExecStart=//p' "$f")
  [ -n "$exec_start" ] || { fail "$name has no ExecStart"; continue; }
  program=${exec_start%% *}
  case "$program" in
    /usr/local/bin/*) [ -x "$bin/$(basename "$program")" ] && ok "$name starts $(basename "$program") of the build" ||
                        fail "$name starts $program, but the build makes no $bin/$(basename "$program")" ;;
    /*) [ -x "$program" ] && ok "$name starts $program (system program)" || fail "$name starts $program, which does not exist here" ;;
    *) fail "$name: ExecStart program '$program' is not an absolute path" ;;
  esac
  grep -qx 'User=panoptes' "$f" || fail "$name does not run as the user panoptes"
  grep -qx 'EnvironmentFile=/etc/panoptes/panoptes.env' "$f" || fail "$name does not read /etc/panoptes/panoptes.env"
  grep -q '^PrivateNetwork=yes' "$f" && fail "$name has PrivateNetwork=yes: DDS would see no network"
  for var in $(grep -o '\${\?[A-Z_][A-Z0-9_]*' <<<"$exec_start" | tr -d '${'); do
    grep -q "^$var=" "$env_file" || grep -q "^Environment=$var=" "$f" ||
      fail "$name uses \$$var, which deploy/systemd/panoptes.env does not define"
  done
done
if command -v systemd-analyze >/dev/null; then
  # Any message is a failure: verify exits 0 on unknown keys and bad values.
  (cd "$tmp/units" && systemd-analyze verify "${instances[@]}") >"$tmp/verify.log" 2>&1
  rc=$?
  if [ "$rc" = 0 ] && ! [ -s "$tmp/verify.log" ]; then
    ok "systemd-analyze verify: ${instances[*]}"
  else
    fail "systemd-analyze verify (exit $rc):"; sed "s|$tmp/units/||g" "$tmp/verify.log" >&2
  fi
else
  # No systemd here: check the structure (sections, Key=Value lines).
  for f in "${unit_files[@]}"; do
    bad=$(grep -nv -e '^\s*$' -e '^[#;]' -e '^\[\(Unit\|Service\|Install\)\]$' -e '^[A-Za-z]\+=' "$f")
    [ -z "$bad" ] || fail "$(basename "$f"): not a unit line: $bad"
  done
  ok "units parse (systemd-analyze is missing: install systemd for a full check)"
fi

if [ "$failures" -gt 0 ]; then
  echo "deploy files: $failures check(s) failed" >&2
  exit 1
fi
echo "deploy files: all checks passed"
