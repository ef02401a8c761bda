#!/usr/bin/env bash
# Runs the learner benchmark twice and writes docs/bench_learner.md (machine, date, output).
#   bench/learner/run.sh [BUILD_DIR]
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
build=${1:-$here/build}
out=$here/docs/bench_learner.md
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} FDP_LOG_LEVEL=${FDP_LOG_LEVEL:-warn}
{
  echo "# Learner benchmarks"
  echo
  echo "Machine: $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(nproc --all) cores; $(date -u '+%F %H:%M') UTC;"
  echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg). OMP_NUM_THREADS=$OMP_NUM_THREADS."
  echo "Produced by \`bench/learner/run.sh\` (two runs; the machine is shared and noisy)."
  echo "Time to publish and apply one full parameter version: see \`docs/bench_graph.md\`."
  for run in 1 2; do
    echo
    echo "## Run $run"
    echo '```'
    "$build/bench/learner/fdp_bench_learner" "$@"
    echo '```'
  done
} > "$out.tmp"
mv "$out.tmp" "$out"
cat "$out"
