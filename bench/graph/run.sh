#!/bin/bash
# Runs fdp_bench_graph three times (the machine is shared: compare the runs) and prints each
# output; the third run also draws its latency distributions (PLOT_PREFIX_latency.png,
# PLOT_PREFIX_round_trip.png). docs/bench_graph.md summarises the latest three.
# Usage: bench/graph/run.sh [build dir] [plot prefix, default docs/bench_graph]
set -euo pipefail
build=${1:-build}
plot=${2:-docs/bench_graph}
export OMP_NUM_THREADS=1 FDP_LOG_LEVEL=error
for i in 1 2 3; do
  echo "## Run $i, $(date -u +'%Y-%m-%d %H:%M UTC')"
  if [ "$i" = 3 ]; then
    "$build/bench/graph/fdp_bench_graph" --plot "$plot"
  else
    "$build/bench/graph/fdp_bench_graph"
  fi
done
