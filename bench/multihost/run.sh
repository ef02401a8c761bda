#!/bin/bash
# Runs fdp_bench_multihost once and writes docs/bench_eval.md (machine, date, load average, the
# table). The namespace row needs root. Usage: bench/multihost/run.sh [build dir] [out file]
set -euo pipefail
build=${1:-build}
out=${2:-docs/bench_eval.md}
export OMP_NUM_THREADS=1 FDP_LOG_LEVEL=error
load_before=$(cut -d' ' -f1-3 /proc/loadavg)
table=$("$build/bench/multihost/fdp_bench_multihost")
load_after=$(cut -d' ' -f1-3 /proc/loadavg)
{
  echo "# Distributed evaluation throughput (fdp_ctl eval)"
  echo
  echo "Produced by \`bench/multihost/run.sh\` (\`fdp_bench_multihost\`): episodes per minute of"
  echo "\`fdp_ctl eval --tasks reach\` over \`fdp_sim worker\`s, with actions from fdp_router + 4"
  echo "fdp_actor processes (the K=4 test checkpoint of \`tests/graph/graph_harness.h\`, 10 DDIM"
  echo "steps), Fast DDS throughout. One host: loopback profile. Three hosts: network namespaces on"
  echo "this machine joined by a bridge (\`tests/multihost/netns.h\`), each running its share of"
  echo "\`deploy/graphs/three_hosts.pbtxt\` with \`fdp_launch\` (router h1, actors h2, 4 workers h3),"
  echo "multi-interface profile with unicast peers, multicast blocked; fdp_ctl runs on h1. The rate"
  echo "comes from the coordinator's own wall time (first assignment to last result)."
  echo
  echo "- machine: $(uname -srm), $(getconf _NPROCESSORS_ONLN) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')"
  echo "- date: $(date -u +'%Y-%m-%d %H:%M UTC')"
  echo "- load average (1/5/15 min) before: $load_before; after: $load_after"
  echo
  echo "$table"
} > "$out"
cat "$out"
