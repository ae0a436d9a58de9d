#!/usr/bin/env bash
# The main job: installs what is missing, builds Release, reproduces the
# paper's experiments (Figures 2-8) into results/paper.db on the embedded farm,
# runs the robustness sweep over the assumptions the paper leaves open, and
# writes the report, results/report.html (one self-contained file; open it in a browser).
# Re-running resumes: runs already in the database are not run again. A sweep
# file that changed since the database was written (sweeps/robustness.json
# gained its pendulum studies) is refused under its old name: move the old
# results/paper.db aside first.
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/deps.sh
echo "== build (Release) =="
# Only the CLI is built, in the same tree and with the same cache options as
# scripts/test.sh (-Werror included: a differing option changes every compile
# command), so that running one after the other rebuilds nothing twice.
MMRL_TARGETS=mmrl scripts/build.sh build -DCMAKE_BUILD_TYPE=Release -DMMRL_WERROR=ON

mkdir -p results
db=results/paper.db
# The figure sweeps have adaptive seeds (10, then batches of 10 while a claim is
# undecided, at most 40; figure8, the costliest per seed, at most 30): the work
# lies between all of them at 10 seeds and every adaptive study at its max
# (measured on a quiet 2-core machine; README, "Set-up").
echo "== 580 runs at 10 seeds (730 planned: sweeps share runs), at most 1300 planned (every adaptive study at its max): about 50 s after the build on 2 cores as measured =="

sweeps=()
for sweep in figure2 figure3 figure4-6 figure7 figure7-b2 heldout-b2 figure5-exact figure8 robustness; do
  sweeps+=("sweeps/$sweep.json")
done
echo "== sweeps: ${sweeps[*]} =="
# The farm's embedded mode: a coordinator and workers in this process, the
# sweeps as one queue in this order (no core idles between two sweeps); each
# sweep's summary is printed as it ends.
build/bin/mmrl local "${sweeps[@]}" --db "$db"
build/bin/mmrl optimum
build/bin/mmrl optimum --experiment pendulum  # under MLQC's b1 task (R = 0.05), as Figure 7's runs
echo "== report =="
build/bin/mmrl report --db "$db" --out results/report.html
echo "== done: results in $db (query it with sqlite3; schema in README.md), report in results/report.html =="
