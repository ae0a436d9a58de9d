#!/usr/bin/env bash
# Configures and builds one build tree. Usage: scripts/build.sh DIR [cmake -D options...]
# Used by reproduce.sh and test.sh; all binaries land in DIR/bin/. With
# MMRL_TARGETS="a b" in the environment only those targets (and what they need)
# are built; the default is everything the configuration enables.
set -euo pipefail
cd "$(dirname "$0")/.."
dir=$1
shift
scripts/npm.sh  # the report's chart libraries, embedded at build time
cmake -S . -B "$dir" -G Ninja "$@" >/dev/null
targets=()
for t in ${MMRL_TARGETS:-}; do targets+=(--target "$t"); done
cmake --build "$dir" -j "$(nproc)" "${targets[@]}"
