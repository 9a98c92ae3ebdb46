#!/bin/bash
# The README's test command: installs what is needed, builds with warnings
# as errors, and runs every test through ctest (unit, integration on real
# DDS for both vendors and across vendors, end-to-end, and each benchmark
# briefly); then each fuzz harness for a bounded time (tests/fuzz/run.sh,
# build-fuzz/) and the unit and bus integration tests again under ASan +
# UBSan (tests/sanitize.sh, build-asan/). Exits non-zero on any failure.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/deploy/setup.sh" --werror --tests "$@"
cd "$root/build"
echo "==> running the tests"
# Benchmarks run briefly here (label bench) so they keep working; their
# full runs are bench/README.md's business.
ctest --output-on-failure -j 2 --timeout 600
echo "==> the fuzz harnesses, 60 s each (tests/fuzz/run.sh)"
"$root/tests/fuzz/run.sh" --time 60
echo "==> the unit and bus integration tests under ASan + UBSan (tests/sanitize.sh)"
"$root/tests/sanitize.sh"
