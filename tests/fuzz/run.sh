#!/bin/bash
# Builds the libFuzzer harnesses (build-fuzz/, clang, -DPANOPTES_FUZZ=ON) and
# runs each for a bounded time on its committed seed corpus
# (tests/fuzz/corpus/<harness>/, written by make_seeds). Part of
# deploy/test.sh; docs/architecture.md, Tests and benchmarks.
#   tests/fuzz/run.sh [--time SECONDS] [--build-dir DIR] [HARNESS ...]
# Exits non-zero when the corpus is not what make_seeds writes, or on any
# crash, leak, sanitizer finding, timeout or out-of-memory of a harness; the
# input that did it is kept in the build folder (the path is printed).
# Prints executions and coverage per harness.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
build="$root/build-fuzz"
seconds=20
harnesses=()
while [ $# -gt 0 ]; do
  case "$1" in
    --time) seconds=$2; shift ;;
    --build-dir) build=$2; shift ;;
    -*) echo "run.sh: unknown option $1" >&2; exit 2 ;;
    *) harnesses+=("$1") ;;
  esac
  shift
done
build=$(realpath -m "$build")  # the steps below change folders
[ ${#harnesses[@]} -gt 0 ] || harnesses=(envelope payload frame_codec config)

command -v clang++ >/dev/null || { echo "run.sh: clang++ is missing: run deploy/setup.sh --tests" >&2; exit 1; }
echo "==> configuring $build (clang, libFuzzer + ASan + UBSan)"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DPANOPTES_FUZZ=ON -DPANOPTES_WERROR=ON >/dev/null
echo "==> building the harnesses"
nice -n 10 cmake --build "$build" -j "$(nproc)" --target fuzzers

# The committed seeds are exactly what make_seeds writes from the schemas,
# the codec and deploy/scenarios (regenerate: build-fuzz/bin/make_seeds
# tests/fuzz/corpus .).
fresh="$build/fuzz/seeds"
rm -rf "$fresh"
"$build/bin/make_seeds" "$fresh" "$root" >/dev/null
if ! diff -r "$fresh" "$root/tests/fuzz/corpus" >/dev/null; then
  echo "FAIL: tests/fuzz/corpus differs from what make_seeds writes:" >&2
  diff -rq "$fresh" "$root/tests/fuzz/corpus" >&2 || true
  echo "  regenerate it with $build/bin/make_seeds $root/tests/fuzz/corpus $root" >&2
  exit 1
fi

# Every finding fatal: ASan (LeakSanitizer included) and UBSan abort, libFuzzer
# exits non-zero and writes the input to crash-*/leak-*/timeout-*/oom-*.
export ASAN_OPTIONS="abort_on_error=1:detect_leaks=1:allocator_may_return_null=0"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
failed=()
for h in "${harnesses[@]}"; do
  bin="$build/bin/fuzz_$h"
  [ -x "$bin" ] || { echo "run.sh: no harness fuzz_$h" >&2; exit 2; }
  work="$build/fuzz/$h"
  rm -rf "$work" && mkdir -p "$work/corpus"
  echo "==> fuzz_$h for ${seconds}s (seeds: tests/fuzz/corpus/$h)"
  # New inputs go to the build folder's corpus; the committed one is read only.
  # -timeout: one input taking 10 s is a finding; -rss_limit_mb: so is 2 GB.
  set +e
  (cd "$work" && nice -n 10 "$bin" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
     -print_final_stats=1 -artifact_prefix="$work/" "$work/corpus" "$root/tests/fuzz/corpus/$h") >"$work/log" 2>&1
  rc=$?
  set -e
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$work/log" | tail -1)
  cov=$(grep -Eo 'cov: [0-9]+ ft: [0-9]+ corp: [0-9]+' "$work/log" | tail -1 || true)
  echo "    ${execs:-0} executions, ${cov:-no coverage line}"
  artifacts=$(ls "$work" | grep -E '^(crash|leak|timeout|oom|slow-unit)-' || true)
  if [ $rc -ne 0 ] || [ -n "$artifacts" ]; then
    echo "FAIL: fuzz_$h (exit $rc): last lines of $work/log:" >&2
    grep -E 'ERROR|SUMMARY|runtime error|FUZZ_CHECK|terminate|what\(\)' "$work/log" | head -20 >&2 || true
    for a in $artifacts; do echo "  input: $work/$a (rerun: $bin $work/$a)" >&2; done
    failed+=("$h")
  fi
done
if [ ${#failed[@]} -gt 0 ]; then
  echo "FAIL: fuzzing found something in: ${failed[*]}" >&2
  exit 1
fi
echo "==> fuzzing: ${#harnesses[@]} harnesses, ${seconds}s each, nothing found"
