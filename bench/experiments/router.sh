#!/usr/bin/env bash
# What the router learned: the multitask FDP K=4 checkpoints (multitask.sh, same seeds) as a
# task x component heatmap of mean router weights over every act() of their held-out evaluations,
# and the weights over one held-out episode of every task for the first seed (phase analysis).
#   bench/experiments/router.sh   -> docs/results/router_heatmap.png, router_weights_TASK.png
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
exp_protocol
fdp_config=${FDP_CONFIG:-$exp_root/learner/configs/fdp_k4.pbtxt}
for s in $seeds; do in_background train_run "$fdp_config" "$data" "$steps" "$s" >/dev/null; done
wait
reports=()
for s in $seeds; do
  reports+=("$(eval_run "$(train_run "$fdp_config" "$data" "$steps" "$s")" "$tasks" "$episodes")")
done
"$fdp_learner" plot-router --json "$(IFS=,; echo "${reports[*]}")" --out "$results/router_heatmap.png"
first=$(train_run "$fdp_config" "$data" "$steps" "${seeds%% *}")
for t in ${tasks//,/ }; do
  "$fdp_learner" plot-weights --checkpoint "$first" --task "$t" --seed 1000000 \
    --out "$results/router_weights_$t.png"
done
