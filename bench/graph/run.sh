#!/bin/bash
# Runs fdp_bench_graph three times (the machine is shared: compare the runs) and prints each
# output; docs/bench_graph.md summarises the latest three. Usage: bench/graph/run.sh [build dir]
set -euo pipefail
build=${1:-build}
export OMP_NUM_THREADS=1 FDP_LOG_LEVEL=error
for i in 1 2 3; do
  echo "## Run $i, $(date -u +'%Y-%m-%d %H:%M UTC')"
  "$build/bench/graph/fdp_bench_graph"
done
