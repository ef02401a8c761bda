#!/bin/bash
# Acting ahead (asynchronous chunks) through a real graph: fdp_router and 4 fdp_actor processes
# serve CHECKPOINT; fdp_sim eval --policy router runs the same held-out episodes with the loop
# paced at HZ (a robot's controller; default 50) three ways: asking for each chunk when the
# last one is spent (act-ahead 0, the baseline), and asking 1 and 2 actions ahead. Prints, per
# arm, the loop's wait per chunk (the first chunk of an episode apart: it cannot be hidden) and
# the success rate, as ratios against the baseline; docs/bench_act_ahead.md keeps the latest.
# Usage: bench/graph/run_act_ahead.sh CHECKPOINT [build dir] [tasks] [episodes] [hz]
set -euo pipefail
ckpt=$(realpath "$1")
build=$(realpath "${2:-build}")
tasks=${3:-reach,button-press,door-open}
episodes=${4:-20}
hz=${5:-50}
export OMP_NUM_THREADS=1 FDP_LOG_LEVEL=error FDP_PROGRESS=off
domain=${FDP_BENCH_DOMAIN:-153}
prefix="ahead$$_"
common=(--dds cyclonedds --domain "$domain" --topic-prefix "$prefix")
work=$(mktemp -d)
pids=()
cleanup() {
  [ ${#pids[@]} -gt 0 ] && kill -INT "${pids[@]}" 2> /dev/null || true
  wait 2> /dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
"$build/router_service/fdp_router" --checkpoint "$ckpt" "${common[@]}" > "$work/router.log" 2>&1 &
pids+=($!)
for i in 0 1 2 3; do
  "$build/actor/fdp_actor" --checkpoint "$ckpt" --component "$i" "${common[@]}" > "$work/actor$i.log" 2>&1 &
  pids+=($!)
done
for _ in $(seq 1 120); do
  "$build/deploy/ctl/fdp_ctl" status --json --listen-ms 700 "${common[@]}" 2> /dev/null |
    python3 -c "import json, sys; s = json.load(sys.stdin); sys.exit(0 if s.get('live_components', 0) >= 4 else 1)" &&
    break
  sleep 0.5
done
echo "# Acting ahead through the graph"
echo
echo "Machine: $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(nproc --all) cores (shared);"
echo "commit $(git rev-parse --short HEAD), $(date -u +'%Y-%m-%d %H:%M UTC'). \`bench/graph/run_act_ahead.sh\`:"
echo "fdp_router + 4 fdp_actor (Cyclone DDS) serving \`$(basename "$ckpt")\`; \`fdp_sim eval --policy"
echo "router --control-hz $hz --threads 2\` on $tasks, $episodes held-out episodes each (the same seeds"
echo "in every arm)."
echo
echo "| act-ahead | wait per later chunk (ms) | vs baseline | wait for the first chunk (ms) | success | episodes |"
echo "|---|---|---|---|---|---|"
for ahead in 0 1 2; do
  for task in ${tasks//,/ }; do
    "$build/sim_worker/fdp_sim" eval --task "$task" --episodes "$episodes" --policy router \
      --trained-on "$ckpt" --control-hz "$hz" --threads 2 --act-ahead "$ahead" \
      --json "$work/ahead$ahead.$task.json" "${common[@]}" > "$work/eval.log" 2>&1 ||
      { cat "$work/eval.log" >&2; exit 1; }
  done
done
# Per arm, over its tasks: waits weighted by the chunks (later) and episodes (first) behind them.
python3 - "$work" "$tasks" <<'PY'
import json, sys
work, tasks = sys.argv[1], sys.argv[2].split(",")
base = None
for ahead in (0, 1, 2):
    later = first = chunks = episodes = successes = 0.0
    for t in tasks:
        r = json.load(open(f"{work}/ahead{ahead}.{t}.json"))
        m, n = r["metrics"], r["episodes"]
        k = m["chunks_later"]
        later += m["chunk_wait_ms_later"] * k
        chunks += k
        first += m["chunk_wait_ms_first"] * n
        episodes += n
        successes += r["successes"]
    later /= chunks
    base = base or later
    print(f"| {ahead} | {later:.2f} | {later / base:.2f}x | {first / episodes:.2f} | "
          f"{100 * successes / episodes:.1f}% | {int(episodes)} |")
PY
