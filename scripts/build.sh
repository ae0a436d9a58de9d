#!/usr/bin/env bash
# Configures and builds one build tree. Usage: scripts/build.sh DIR [cmake -D options...]
# Used by reproduce.sh and test.sh; all binaries land in DIR/bin/.
set -euo pipefail
cd "$(dirname "$0")/.."
dir=$1
shift
scripts/npm.sh  # the report's chart libraries, embedded at build time
cmake -S . -B "$dir" -G Ninja "$@" >/dev/null
cmake --build "$dir" -j "$(nproc)"
