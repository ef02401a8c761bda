#!/bin/bash
# Where a denoising step's time goes in the distributed graph: fdp_bench_graph --profile runs the
# messaging cell (fdp_router + 4 fdp_actor, width-8 components, Cyclone, one client back to back)
# under a system-wide `perf record -a` (leaf frames), and profile_summary.py splits the samples by process,
# thread, library and function. Prints markdown (docs/bench_graph_profile.md holds the latest).
# Needs perf (Debian: linux-perf) and root or kernel.perf_event_paranoid <= 0.
# Usage: bench/graph/run_profile.sh [build dir] [seconds, default 10]
set -euo pipefail
build=${1:-build}
seconds=${2:-10}
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
export OMP_NUM_THREADS=1 FDP_LOG_LEVEL=error
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo "Run $(date -u +'%Y-%m-%d %H:%M UTC'), commit $(git -C "$here" rev-parse --short HEAD), load average $(cut -d' ' -f1-3 /proc/loadavg)"
"$build/bench/graph/fdp_bench_graph" --profile "$work/perf.data" --profile-seconds "$seconds" 2>/dev/null
perf script -i "$work/perf.data" -F pid,tid,comm,period,ip,sym,dso 2>/dev/null \
  | python3 "$here/profile_summary.py"
