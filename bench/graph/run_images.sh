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
  echo "Produced by \`bench/graph/run_images.sh\` (\`fdp_bench_images\`, three runs; then the"
  echo "simulation worker's side: render time per frame, \`fdp_bench_sim render\`, and peak memory)."
  echo "Training steps/s of the image configs: \`fdp_bench_learner\` (its image rows, \`docs/bench_learner.md\`)."
  for run in 1 2 3; do
    echo
    echo "## Run $run"
    echo
    "$build/bench/graph/fdp_bench_images" "$@"
  done
  echo
  "$build/bench/sim/fdp_bench_sim" render 2>/dev/null | sed '1d'
  echo
  echo "## Peak resident memory of a simulation worker's work, with and without frames"
  echo
  echo "| command | peak RSS (MB) |"
  echo "|---|---:|"
  tmp=$(mktemp -d)
  for cmd in "collect --task reach --episodes 5 --out $tmp/a.hdf5" \
             "collect --task reach --episodes 5 --images 64x64 --out $tmp/b.hdf5"; do
    # shellcheck disable=SC2086
    rss=$("$here/bench/peak_rss.sh" "$build/sim_worker/fdp_sim" $cmd)
    echo "| \`fdp_sim ${cmd//$tmp\//}\` | $rss |"
  done
  rm -rf "$tmp"
} > "$out.tmp"
mv "$out.tmp" "$out"
cat "$out"
