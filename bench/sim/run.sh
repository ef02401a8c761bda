#!/usr/bin/env bash
# Runs the sim benchmarks and writes docs/bench_sim.md and docs/sim_strategies.md.
#   bench/sim/run.sh [build-dir]
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
build=${1:-$here/build}
cpu="$(lscpu | sed -n 's/^Model name:[[:space:]]*//p' | head -1) (family $(lscpu | sed -n 's/^CPU family:[[:space:]]*//p'), model $(lscpu | sed -n 's/^Model:[[:space:]]*//p'))"
stamp="$(date -u '+%Y-%m-%d %H:%M UTC'), $(nproc) CPUs: ${cpu}"
{
  echo "# fdp_sim benchmarks"
  echo
  echo "Machine: ${stamp}. Produced by \`bench/sim/run.sh\` (\`fdp_bench_sim\`)."
  echo "Load average when the run started: $(cut -d' ' -f1-3 /proc/loadavg) (other engineers' builds"
  echo "and tests share the 2 cores), so the multi-thread rows mostly show what sharing costs; on an"
  echo "idle machine they are where parallel speed-up would show. Each figure is the median of 5 runs"
  echo "and is set against a baseline measured in the same run: the bare scene's raw mj_step rate,"
  echo "one thread with one environment, one env step (for rendering), low-dim collection on one"
  echo "thread. OpenMP runs with OMP_WAIT_POLICY=passive (fdp_sim and the bench set it, see"
  echo "sim_worker/omp_env.h): with libgomp's default spinning, 2 threads stepping in lockstep fell to"
  echo "0.04x-0.34x of one thread on this shared machine."
  echo
  "$build/bench/sim/fdp_bench_sim" 2>/dev/null | sed '1d'
  echo
  echo "## Peak resident memory of fdp_sim (target for a simulation worker: <= 100 MB)"
  echo
  echo "| command | peak RSS (MB) |"
  echo "|---|---:|"
  tmp=$(mktemp -d)
  for cmd in "eval --task all --episodes 5" \
             "collect --task pick-place --episodes 20 --out $tmp/a.hdf5" \
             "collect --task pick-place --episodes 20 --images 84x84 --out $tmp/b.hdf5"; do
    # shellcheck disable=SC2086
    rss=$("$here/bench/peak_rss.sh" "$build/sim_worker/fdp_sim" $cmd)
    echo "| \`fdp_sim ${cmd//$tmp\//}\` | $rss |"
  done
  rm -rf "$tmp"
} > "$here/docs/bench_sim.md.tmp"
mv "$here/docs/bench_sim.md.tmp" "$here/docs/bench_sim.md"
{
  echo "# Scripted strategies: success over 50 seeds"
  echo
  echo "Machine: ${stamp}. Produced by \`bench/sim/run.sh\` (\`fdp_bench_sim_strategies 50\`):"
  echo "every strategy of every task alone, seeds 0-49, success = the task predicate holds at"
  echo "any step within the task's max_steps."
  echo
  "$build/bench/sim/fdp_bench_sim_strategies" 50
} > "$here/docs/sim_strategies.md.tmp"
mv "$here/docs/sim_strategies.md.tmp" "$here/docs/sim_strategies.md"
echo "wrote docs/bench_sim.md and docs/sim_strategies.md"
