#!/bin/bash
# The soak on both DDS vendors (fdp_bench_soak: >= 10,000 act() calls from 4 clients while 50
# actor and 5 router SIGKILLs happen under fdp_launch) into docs/soak.md, with the machine and
# date; docs/reliability.md summarises it. Exit 1 when a run lost a call or fell short.
# Usage: bench/soak/run.sh [build dir] [extra fdp_bench_soak flags...]
set -euo pipefail
build=${1:-build}
shift || true
out=docs/soak.md
export OMP_NUM_THREADS=1 FDP_LOG_LEVEL=error
status=0
{
  echo "# Soak: the graph under kills and load"
  echo
  echo "Machine: $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(nproc --all) cores (shared:"
  echo "other work ran beside it); commit $(git rev-parse --short HEAD). Produced by"
  echo "\`bench/soak/run.sh\`."
  echo
  domain=150
  for vendor in cyclonedds fastdds; do
    "$build/bench/soak/fdp_bench_soak" --vendor "$vendor" --domain "$domain" "$@" || status=1
    domain=$((domain + 1))
    echo
  done
} > "$out.tmp"
mv "$out.tmp" "$out"
cat "$out"
exit $status
