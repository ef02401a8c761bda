#!/usr/bin/env bash
# Runs fdp_bench_images three times (the machine is shared and noisy: compare the runs) and
# writes docs/bench_images.md (machine, date, output). Usage: bench/graph/run_images.sh [BUILD_DIR]
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
build=${1:-$here/build}
out=$here/docs/bench_images.md
export OMP_NUM_THREADS=1 FDP_LOG_LEVEL=error
{
  echo "# Image policies served: cost against low-dim"
  echo
  echo "Machine: $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(nproc --all) cores; $(date -u '+%F %H:%M') UTC;"
  echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)."
  echo "Produced by \`bench/graph/run_images.sh\` (\`fdp_bench_images\`, three runs). Training"
  echo "steps/s of the image configs: \`docs/bench_learner.md\`; render time per frame at 64x64:"
  echo "\`docs/bench_sim.md\`."
  for run in 1 2 3; do
    echo
    echo "## Run $run"
    echo
    "$build/bench/graph/fdp_bench_images" "$@"
  done
} > "$out.tmp"
mv "$out.tmp" "$out"
cat "$out"
