#!/usr/bin/env bash
# Installs the Debian bookworm packages mmrl-farm needs, and only those that
# are missing: `apt-get` runs only when something is not installed, so a
# second call does nothing. Run as root (or with sudo available).
# Extra package names on the command line are installed too (scripts/test.sh
# passes `chromium` for the report's browser test and `slurm-wlm munge` for the
# single-node Slurm test). Node and npm come from
# Debian only when no `npm` is on the PATH.
set -euo pipefail

packages=(
  g++ cmake ninja-build pkg-config
  libeigen3-dev libtbb-dev libabsl-dev
  libprotobuf-dev protobuf-compiler
  libsqlite3-dev sqlite3
  libgrpc++-dev protobuf-compiler-grpc
  libgtest-dev libbenchmark-dev
  clang-format
  "$@"
)
if ! command -v npm >/dev/null 2>&1; then
  packages+=(nodejs npm)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "deps: all ${#packages[@]} Debian packages are installed"
  exit 0
fi

sudo=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then
    sudo="sudo"
  else
    echo "deps: missing packages (${missing[*]}) and not root; run as root or install sudo" >&2
    exit 1
  fi
fi
echo "deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
