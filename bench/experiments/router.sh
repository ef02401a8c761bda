#!/usr/bin/env bash
# What the router learned: the multitask FDP K=4 checkpoints (multitask.sh, same seeds) as a
# task x component heatmap of mean router weights over every act() of their held-out evaluations,
# one per training seed (components are not comparable across seeds: nothing ties component i of
# one run to component i of another), and the weights over one held-out episode of every task
# for the first seed (phase analysis).
#   bench/experiments/router.sh   -> docs/results/router_heatmap_seedS.png, router_weights_TASK.png
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
exp_protocol
fdp_config=${FDP_CONFIG:-$exp_root/learner/configs/fdp_k4.pbtxt}
for s in $seeds; do in_background train_run "$fdp_config" "$data" "$steps" "$s" >/dev/null; done
wait
for s in $seeds; do
  "$fdp_learner" plot-router --out "$results/router_heatmap_seed$s.png" \
    --json "$(eval_run "$(train_run "$fdp_config" "$data" "$steps" "$s")" "$tasks" "$episodes")"
done
first=$(exp_checkpoint "$(train_run "$fdp_config" "$data" "$steps" "${seeds%% *}")")
for t in ${tasks//,/ }; do
  "$fdp_learner" plot-weights --checkpoint "$first" --task "$t" --seed 1000000 \
    --out "$results/router_weights_$t.png"
done
