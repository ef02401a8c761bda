#!/usr/bin/env bash
# Top-k at inference: the multitask FDP K=4 checkpoints (bench/experiments/multitask.sh, same
# seeds) evaluated with only each request's k largest router weights, k = 1..4, with act()
# latency (p50 over every call of the evaluation, one thread) beside the success rate.
#   bench/experiments/topk.sh   -> docs/results/topk.{md,json}
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
exp_protocol
fdp_config=${FDP_CONFIG:-$exp_root/learner/configs/fdp_k4.pbtxt}
t0=$SECONDS
for s in $seeds; do in_background train_run "$fdp_config" "$data" "$steps" "$s" >/dev/null; done
wait
for s in $seeds; do
  ckpt=$(train_run "$fdp_config" "$data" "$steps" "$s")
  for k in 1 2 3; do in_background eval_run "$ckpt" "$tasks" "$episodes" --top-k "$k" >/dev/null; done
done
wait
groups=() latency_rows=()
for k in 1 2 3 4; do
  reports=()
  for s in $seeds; do
    ckpt=$(train_run "$fdp_config" "$data" "$steps" "$s")
    if [ "$k" = 4 ]; then reports+=("$(eval_run "$ckpt" "$tasks" "$episodes")")
    else reports+=("$(eval_run "$ckpt" "$tasks" "$episodes" --top-k "$k")"); fi
  done
  groups+=(--group "top-$k" "${reports[@]}")
  latency_rows+=("| top-$k | $(python3 -c '
import json, statistics, sys
v = [json.load(open(p))["metrics"]["act_ms_p50"] for p in sys.argv[1:]]
print(f"{statistics.median(v):.2f} ms (median over {len(v)} runs of each run'"'"'s p50)")' "${reports[@]}") |")
done
out=$results/topk
python3 "$exp_root/bench/experiments/results.py" table --md "$out.md" --json "$out.json" \
  --title "Top-k of K=4 components at inference" \
  --note "$(exp_machine); \`bench/experiments/topk.sh\`, $((SECONDS - t0)) s wall (trainings shared with multitask.sh)." \
  --note "The multitask FDP K=4 checkpoints ($(echo $seeds | wc -w) training seeds), $episodes held-out episodes per task and seed; top-4 = all components." \
  "${groups[@]}"
{
  echo
  echo "act() latency in process (one thread, batch 1, DDIM-10, while the other core evaluates too):"
  echo
  echo "| k | act() p50 |"
  echo "|---|---|"
  printf '%s\n' "${latency_rows[@]}"
} >> "$out.md"
