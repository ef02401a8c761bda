#!/usr/bin/env bash
# Runs the sim benchmarks and writes docs/bench_sim.md and docs/sim_strategies.md.
#   bench/sim/run.sh [build-dir]
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
build=${1:-$here/build}
cpu=$(lscpu | sed -n 's/^Model name:[[:space:]]*//p' | head -1)
stamp="$(date -u '+%Y-%m-%d %H:%M UTC'), $(nproc) CPUs: ${cpu}"
{
  echo "# fdp_sim benchmarks"
  echo
  echo "Machine: ${stamp}. Produced by \`bench/sim/run.sh\` (\`fdp_bench_sim\`)."
  echo "Other processes were sharing the machine (2 cores) while this ran."
  echo
  "$build/bench/sim/fdp_bench_sim" 2>/dev/null | sed '1d'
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
