#!/usr/bin/env bash
# Runs the policy benchmarks and writes docs/bench_policy.md (machine, date, output).
#   bench/policy/run.sh [BUILD_DIR]
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
build=${1:-$here/build}
out=$here/docs/bench_policy.md
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
{
  echo "# Policy benchmarks"
  echo
  echo "Machine: $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(nproc --all) cores; $(date -u +%F)."
  echo "OMP_NUM_THREADS=$OMP_NUM_THREADS. Every figure is the median of repeated runs (the machine is shared)."
  echo "Produced by \`bench/policy/run.sh\`."
  echo
  for w in 128 256; do
    echo '```'
    "$build/bench/policy/bench_policy" --width "$w" --reps 60 --train-reps 10
    echo '```'
    echo
  done
  echo '```'
  "$build/bench/policy/bench_policy" --unet 64 128 256 --reps 15
  echo '```'
  echo
} > "$out.tmp"
mv "$out.tmp" "$out"
cat "$out"
