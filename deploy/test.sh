#!/bin/bash
# The README's test command: installs what is needed, builds with warnings
# as errors, and runs every test through ctest (unit, integration on real
# DDS for both vendors and across vendors, end-to-end, and each benchmark
# briefly). Exits non-zero on any failure.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/deploy/setup.sh" --werror --tests "$@"
cd "$root/build"
echo "==> running the tests"
# Benchmarks run briefly here (label bench) so they keep working; their
# full runs are bench/README.md's business.
ctest --output-on-failure -j 2 --timeout 600
