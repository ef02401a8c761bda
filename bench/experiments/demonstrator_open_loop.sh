#!/usr/bin/env bash
# How much does executing a plan open loop cost the scripted demonstrator itself? Each task of
# the multitask set, 50 held-out episodes, the demonstrator re-planning every step (1) or
# planning H steps from one observation as a diffusion policy's chunk does (8, 16).
#   bench/experiments/demonstrator_open_loop.sh [BUILD_DIR]   -> docs/results/demonstrator_open_loop.md
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
build=${1:-$here/build}
out=$here/docs/results/demonstrator_open_loop.md
export OMP_NUM_THREADS=1
tasks="reach push pick-place drawer-open door-open button-press"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
{
  echo "# The scripted demonstrator executed open loop"
  echo
  echo "Commit $(git -C "$here" rev-parse --short HEAD), $(getconf _NPROCESSORS_ONLN) cores ($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')), $(date -u +%F), \`bench/experiments/demonstrator_open_loop.sh\`."
  echo "50 episodes per task from the evaluation seeds (1000000..1000049), mixed strategies."
  echo "Open loop H: the demonstrator plans H steps from one observation (imagining the hand"
  echo "following its targets, everything else frozen), as a diffusion policy executes a chunk."
  echo
  echo "| task | closed loop (H=1) | H=8 | H=16 |"
  echo "|---|---|---|---|"
  for t in $tasks; do
    row="| $t"
    for h in 1 8 16; do
      "$build/sim_worker/fdp_sim" eval --task "$t" --episodes 50 --open-loop "$h" --threads 1 \
        --json "$tmp/$t.$h.json" > "$tmp/$t.$h.txt" 2>/dev/null
      line=$(grep -E "^$t " "$tmp/$t.$h.txt")
      row="$row | $(echo "$line" | sed -E 's/.*success +([0-9]+)\/([0-9]+) +\( *([0-9.]+)%, 95% CI +([0-9]+)- *([0-9]+)%\).*/\1\/\2 (\3%, CI \4-\5%)/')"
    done
    echo "$row |"
  done
} > "$out.tmp"
mv "$out.tmp" "$out"
cat "$out"
