#!/usr/bin/env bash
# Top-k at inference: the multitask FDP K=4 checkpoints (bench/experiments/multitask.sh, same
# seeds) evaluated with only each request's k largest router weights, k = 1..4, with act()
# latency (p50 over every call of the evaluation, one thread) beside the success rate; and the
# same for FDP K=4 trained with component dropout 0.5 (configs/fdp_k4_dropout.pbtxt, seeds
# $DROPOUT_SEEDS, default 1; DROPOUT_SEEDS="" leaves that arm out), so that subsets of
# components were trained as policies.
#   bench/experiments/topk.sh   -> docs/results/topk.{md,json,png}
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
exp_protocol
fdp_config=${FDP_CONFIG:-$exp_root/learner/configs/fdp_k4.pbtxt}
dropout_config=${DROPOUT_CONFIG:-$exp_root/bench/experiments/configs/fdp_k4_dropout.pbtxt}
dropout_seeds=${DROPOUT_SEEDS-1}
arms=("$fdp_config|$seeds|")
[ -n "$dropout_seeds" ] && arms+=("$dropout_config|$dropout_seeds|, dropout 0.5")
t0=$SECONDS
for arm in "${arms[@]}"; do
  IFS='|' read -r config arm_seeds _ <<< "$arm"
  for s in $arm_seeds; do in_background train_run "$config" "$data" "$steps" "$s" >/dev/null; done
done
wait
for arm in "${arms[@]}"; do
  IFS='|' read -r config arm_seeds _ <<< "$arm"
  for s in $arm_seeds; do
    ckpt=$(train_run "$config" "$data" "$steps" "$s")
    in_background eval_run "$ckpt" "$tasks" "$episodes" >/dev/null
    for k in 1 2 3; do in_background eval_run "$ckpt" "$tasks" "$episodes" --top-k "$k" >/dev/null; done
  done
done
wait
groups=() latency_rows=()
for arm in "${arms[@]}"; do
 IFS='|' read -r config arm_seeds label <<< "$arm"
 for k in 1 2 3 4; do
  reports=()
  for s in $arm_seeds; do
    ckpt=$(train_run "$config" "$data" "$steps" "$s")
    if [ "$k" = 4 ]; then reports+=("$(eval_run "$ckpt" "$tasks" "$episodes")")
    else reports+=("$(eval_run "$ckpt" "$tasks" "$episodes" --top-k "$k")"); fi
  done
  groups+=(--group "top-$k$label" "${reports[@]}")
  latency_rows+=("| top-$k$label | $(python3 -c '
import json, statistics, sys
v = [json.load(open(p))["metrics"]["act_ms_p50"] for p in sys.argv[1:]]
print(f"{statistics.median(v):.2f} ms (median over {len(v)} runs of each run'"'"'s p50)")' "${reports[@]}") |")
 done
done
out=$results/topk
python3 "$exp_root/bench/experiments/results.py" table --md "$out.md" --json "$out.json" \
  --title "Top-k of K=4 components at inference" \
  --note "$(exp_machine); \`bench/experiments/topk.sh\`, $((SECONDS - t0)) s wall (trainings shared with multitask.sh)." \
  --note "The multitask FDP K=4 checkpoints ($(echo $seeds | wc -w) training seeds) $([ -n "$dropout_seeds" ] && echo "and FDP K=4 trained with component dropout 0.5 (seeds $dropout_seeds)"), $episodes held-out episodes per task and seed; top-4 = all components." \
  "${groups[@]}"
{
  echo
  echo "act() latency in process (one thread, batch 1, DDIM-10, while the other core evaluates too)."
  echo "Each figure comes from its evaluation's own (cached) run, with the build of that day: arms"
  echo "evaluated on different days are not comparable (docs/results/README.md §4 has a same-build"
  echo "comparison):"
  echo
  echo "| k | act() p50 |"
  echo "|---|---|"
  printf '%s\n' "${latency_rows[@]}"
} >> "$out.md"
exp_plot_table "$out.png" "Top-k of K=4 at inference: mean over tasks" "FDP K=4" "$out.json"
