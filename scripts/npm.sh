#!/usr/bin/env bash
# Installs the pinned npm packages (package-lock.json) into node_modules/ with
# `npm ci`, only when node_modules/ is missing or older than the lock file.
# The report (dashboard/) embeds vega, vega-lite and vega-embed from there at
# build time; the browser test uses playwright-core. Needs node and npm
# (scripts/deps.sh installs Debian's when there are none).
set -euo pipefail
cd "$(dirname "$0")/.."
stamp=node_modules/.package-lock.json
if [ -f "$stamp" ] && [ "$stamp" -nt package-lock.json ]; then
  echo "npm: node_modules is up to date with package-lock.json"
  exit 0
fi
echo "npm: npm ci (package-lock.json)"
npm ci --no-audit --no-fund --loglevel=error
