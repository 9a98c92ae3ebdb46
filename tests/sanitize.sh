#!/bin/bash
# The unit and integration tests of the code that takes hostile input (see
# `targets` below) built with AddressSanitizer (LeakSanitizer included) and
# UndefinedBehaviorSanitizer, every finding fatal, in build-asan/ (gcc,
# -DPANOPTES_SANITIZE=address,undefined). Part of deploy/test.sh;
# docs/architecture.md, Tests and benchmarks, says what it covers and what
# it costs.
#   tests/sanitize.sh [--build-dir DIR]
# Builds only the test programs it runs. Exits non-zero on a build failure,
# a failing test or any sanitizer finding.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build="$root/build-asan"
while [ $# -gt 0 ]; do
  case "$1" in
    --build-dir) build=$2; shift ;;
    *) echo "sanitize.sh: unknown option $1" >&2; exit 2 ;;
  esac
  shift
done

build=$(realpath -m "$build")  # the steps below change folders
# What runs, and why only this: the tests labelled unit or integration of
# these programs, the code that takes hostile input from the network and
# from disk (common_unit_tests: config, frame codec, frame gate, payload
# checks, sequence tracking, flags, geometry, logging; alarm_outbox_test:
# the outbox's records on damaged files; alarm_engine_test and
# alarm_intake_test: the alarm core fed hostile steps, statuses and 4,096
# targets at once; bus_test and channels_test: real Fast DDS and Cyclone
# DDS participants on loopback, every vendor pair). Built
# cold this step takes 447 s on CI's 2 cores, about 390 of them compiling
# (measured, clean-clone CI run); all the unit and integration tests would need
# the whole tree built instrumented: 36 CPU minutes, about 18 minutes on 2
# cores, past the CI budget. docs/architecture.md, Tests and benchmarks.
unit_targets=(common_unit_tests alarm_outbox_test alarm_engine_test alarm_intake_test)
integration_targets=(bus_test channels_test)
targets=("${unit_targets[@]}" "${integration_targets[@]}")

start=$(date +%s)
# Not -DPANOPTES_WERROR=ON: under -fsanitize=address gcc 12 warns
# -Wmaybe-uninitialized inside libstdc++'s <regex> (std::function in
# _State, from config_checks.cpp's std::regex), a known false positive of
# the instrumented code; the main build keeps warnings as errors and the
# clang fuzz build does too (-Werror) on the same sources.
echo "==> configuring $build (ASan + UBSan)"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DPANOPTES_SANITIZE=address,undefined >/dev/null
echo "==> building ${targets[*]}"
nice -n 10 cmake --build "$build" -j "$(nproc)" --target "${targets[@]}"

# Every finding aborts the test (exit code, and the report in its output).
# No suppressions: these programs need none (LeakSanitizer and UBSan are
# clean on them, Debian's libraries included); the one third-party
# exception is below, where the integration tests run.
export ASAN_OPTIONS="abort_on_error=1:detect_leaks=1:strict_string_checks=1:check_initialization_order=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"

cd "$build"
# Runs the unit and integration tests whose program is one of $@ (the
# others are not built here), picked by ctest number, but those named by
# $skip: delivery-rate checks (BusPair.FullFramesAt30Hz: 99 % of 30 Hz
# 921,600-byte frames, best effort), which measure speed, not memory, and
# an instrumented build is 2-3 times slower by design; the main ctest run
# keeps them.
export skip='BusPair\.FullFramesAt30Hz'
run() {
  local numbers
  numbers=$(ctest --show-only=json-v1 | python3 -c '
import json, os, re, sys
programs = set(sys.argv[1:])
tests = json.load(sys.stdin)["tests"]
def labels(t):
    for p in t.get("properties", []):
        if p["name"] == "LABELS":
            return set(p["value"])
    return set()
skip = re.compile(os.environ["skip"])
print(",".join(str(i + 1) for i, t in enumerate(tests)
               if labels(t) & {"unit", "integration"} and t.get("command")
               and os.path.basename(t["command"][0]) in programs and not skip.search(t["name"])))' "$@")
  [ -n "$numbers" ] || { echo "sanitize.sh: no tests found for $*" >&2; exit 1; }
  echo "==> $(tr ',' '\n' <<<"$numbers" | wc -l) tests of $* under ASan + UBSan"
  ctest --output-on-failure -j 2 --timeout 600 -I "0,0,0,$numbers"
}
run "${unit_targets[@]}"
# Fast DDS 2.9.1 (Debian's libfastrtps, not instrumented) allocates each
# reader's StatisticsReaderImpl part and frees it in ~RTPSReader with a
# sized delete of another size: ASan's new-delete-type-mismatch, inside the
# library, on every Fast DDS reader deleted. ASan has no suppression file
# entry for that check, so it is off for the programs that open Fast DDS
# participants, and only for them; every other check stays on.
ASAN_OPTIONS="$ASAN_OPTIONS:new_delete_type_mismatch=0" run "${integration_targets[@]}"
echo "==> sanitizers: clean ($(( $(date +%s) - start )) s)"
