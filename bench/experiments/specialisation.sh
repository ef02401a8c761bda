#!/usr/bin/env bash
# Router specialisation: FDP K=4 (fdp_k4.pbtxt) trained with train.router_specialisation = λ,
# the weight of the routing-information term (policy/router/router.h), for λ in $LAMBDAS
# (default "0 0.1 1"; 0 is the shipped config, whose runs multitask.sh caches), same seeds and
# protocol as multitask.sh. Each checkpoint is evaluated with all four components, top-2 and
# top-1 (a router that specialises should lose less when components are left out);
# the table gives success, and the task-level routing information of the evaluations' mean
# router weights (0: every task weighed alike; ln 4 = 1.386 at most) with the largest weight.
#   bench/experiments/specialisation.sh -> docs/results/specialisation.{md,json},
#                                          docs/results/router_heatmap_lambdaL_seedS.png
#   STEPS other than 8000 -> docs/results/specialisation.stepsSTEPS.{md,json},
#                            docs/results/router_heatmap_lambdaL_seedS.stepsSTEPS.png
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
exp_protocol
fdp_config=${FDP_CONFIG:-$exp_root/learner/configs/fdp_k4.pbtxt}
lambdas=${LAMBDAS:-0 0.1 1}
t0=$SECONDS
suffix=""  # the first table (8000 steps) keeps its names
[ "$steps" != 8000 ] && suffix=.steps$steps
mkdir -p "$exp_cache/configs"
config_for() {  # LAMBDA -> the config file trained with it
  if [ "$1" = 0 ]; then echo "$fdp_config"; return; fi
  local c=$exp_cache/configs/$(basename "$fdp_config" .pbtxt)_spec$1.pbtxt
  # A train block exists in every shipped config: the term goes inside it.
  grep -q '^train {' "$fdp_config" || { echo "$fdp_config: no 'train {' block" >&2; exit 1; }
  sed "s/^train {/train {\n  router_specialisation: $1/" "$fdp_config" > "$c.tmp" && mv "$c.tmp" "$c"
  echo "$c"
}
for l in $lambdas; do
  for s in $seeds; do in_background train_run "$(config_for "$l")" "$data" "$steps" "$s" >/dev/null; done
done
wait
for l in $lambdas; do
  for s in $seeds; do
    ckpt=$(train_run "$(config_for "$l")" "$data" "$steps" "$s")
    in_background eval_run "$ckpt" "$tasks" "$episodes" >/dev/null
    in_background eval_run "$ckpt" "$tasks" "$episodes" --top-k 2 >/dev/null
    in_background eval_run "$ckpt" "$tasks" "$episodes" --top-k 1 >/dev/null
  done
done
wait
groups=() rows=()
for l in $lambdas; do
  all=() top2=() top1=()
  for s in $seeds; do
    ckpt=$(train_run "$(config_for "$l")" "$data" "$steps" "$s")
    all+=("$(eval_run "$ckpt" "$tasks" "$episodes")")
    top2+=("$(eval_run "$ckpt" "$tasks" "$episodes" --top-k 2)")
    top1+=("$(eval_run "$ckpt" "$tasks" "$episodes" --top-k 1)")
  done
  groups+=(--group "λ=$l" "${all[@]}" --group "λ=$l, top-2" "${top2[@]}"
           --group "λ=$l, top-1" "${top1[@]}")
  rows+=("| $l | $(python3 "$exp_root/bench/experiments/results.py" routing "${all[@]}") |")
  "$fdp_learner" plot-router --json "${all[0]}" --out "$results/router_heatmap_lambda${l}_seed${seeds%% *}$suffix.png"
done
out=$results/specialisation$suffix
python3 "$exp_root/bench/experiments/results.py" table --md "$out.md" --json "$out.json" \
  --title "Router specialisation: FDP K=4 trained with the routing-information term (DDIM-10)" \
  --note "$(exp_machine); \`bench/experiments/specialisation.sh\`, $((SECONDS - t0)) s wall for this invocation (cached runs cost nothing)." \
  --note "\`${fdp_config#$exp_root/}\` with train.router_specialisation = λ; $steps steps; $(echo $seeds | wc -w) training seeds ($seeds); $demos demos per task; $episodes held-out episodes per task and seed; top-k keeps each request's k largest router weights." \
  "${groups[@]}"
{
  echo
  echo "What the router does with every component (the evaluations' mean router weight per task;"
  echo "routing information between tasks in nats, mean ± s.e. over seeds; ln 4 = 1.386 at most):"
  echo
  echo "| λ | routing information | largest mean weight |"
  echo "|---|---|---|"
  printf '%s\n' "${rows[@]}"
} >> "$out.md"
cat "$out.md"
