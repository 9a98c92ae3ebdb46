#!/bin/bash
# The README's run command: installs what is needed, builds, and starts
# Panoptes locally on the built-in synthetic scene. Ctrl-C stops it.
#   deploy/demo.sh [--no-install] [any deploy/run-local.sh option: --seconds N --config SITE --out DIR ...]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
setup_args=()
demo_args=()
while [ $# -gt 0 ]; do
  case "$1" in
    --no-install) setup_args+=("$1") ;;
    *) demo_args+=("$1") ;;
  esac
  shift
done
"$root/deploy/setup.sh" "${setup_args[@]}"
exec "$root/deploy/run-local.sh" "${demo_args[@]}"
