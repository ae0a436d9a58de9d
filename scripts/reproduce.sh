#!/usr/bin/env bash
# The main job: installs what is missing, builds Release, and reproduces the
# paper's experiments (Figures 2-8) into results/paper.db.
# Re-running resumes: runs already in the database are not run again.
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/deps.sh
echo "== build (Release) =="
scripts/build.sh build -DCMAKE_BUILD_TYPE=Release -DMMRL_BUILD_TESTS=OFF -DMMRL_BUILD_BENCH=OFF

mkdir -p results
db=results/paper.db
for sweep in figure2 figure3 figure4-6 figure7 figure8; do
  echo "== sweep $sweep =="
  build/bin/mmrl run-sweep "sweeps/$sweep.json" --db "$db"
done
build/bin/mmrl optimum
echo "== done: results in $db (query it with sqlite3; schema in README.md) =="
