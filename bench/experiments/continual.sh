#!/usr/bin/env bash
# Continual learning (the paper's protocol on our suite): an FDP K=4 base on 4 tasks, then one
# new task at a time, each added as one new component (new-component adaptation, the earlier
# components frozen), up to 12 components; after every stage every task seen so far is evaluated
# on held-out seeds. Two arms: without replay, and with a buffer of 5 demos of every earlier task.
#   bench/experiments/continual.sh   -> docs/results/continual.{md,json,png} (+ continual.replay.*)
#   BASE_TASKS=... ADDED_TASKS=... STAGE_STEPS=2000 REPLAY_DEMOS=5 to change the protocol
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
SEEDS=${SEEDS:-1} TASKS=${BASE_TASKS:-reach,push,drawer-open,button-press} exp_protocol
config=${FDP_CONFIG:-$exp_root/learner/configs/fdp_k4.pbtxt}
added=${ADDED_TASKS:-pick-place,door-open,drawer-close,door-close,window-open,window-close,reach-wall,button-press-topdown}
stage_steps=${STAGE_STEPS:-2000}
replay_demos=${REPLAY_DEMOS:-5}
t0=$SECONDS
# stage_chain ARM SEED: runs (or finds) every stage of one arm; prints "TASKS CHECKPOINT" a stage.
stage_chain() {
  local arm=$1 seed=$2 seen=$tasks ckpt replay="" t new
  ckpt=$(train_run "$config" "$data" "$steps" "$seed")
  echo "$seen $ckpt"
  for spec in ${data//,/ }; do replay="$replay,$spec:$replay_demos"; done
  for t in ${added//,/ }; do
    new=$(collect_data "$t" "$demos")
    if [ "$arm" = replay ]; then
      ckpt=$(adapt_run "$ckpt" new-component "$new" "$stage_steps" "$seed" "${replay#,}")
    else
      ckpt=$(adapt_run "$ckpt" new-component "$new" "$stage_steps" "$seed")
    fi
    replay="$replay,$new:$replay_demos"
    seen="$seen,$t"
    echo "$seen $ckpt"
  done
}
for t in ${added//,/ }; do collect_data "$t" "$demos" >/dev/null; done  # before the arms run
for s in $seeds; do
  for arm in none replay; do in_background stage_chain "$arm" "$s" >/dev/null; done
done
wait
for s in $seeds; do
  for arm in none replay; do
    while read -r seen ckpt; do in_background eval_run "$ckpt" "$seen" "$episodes" >/dev/null; done \
      < <(stage_chain "$arm" "$s")
  done
done
wait
for arm in none replay; do
  groups=()
  stage=0
  while read -r seen ckpt; do
    label="stage $stage (K=$((4 + stage)))"
    groups+=(--group "$label")
    for s in $seeds; do
      groups+=("$(eval_run "$(stage_chain "$arm" "$s" | sed -n "$((stage + 1))p" | cut -d' ' -f2)" "$seen" "$episodes")")
    done
    stage=$((stage + 1))
  done < <(stage_chain "$arm" "${seeds%% *}")
  if [ "$arm" = replay ]; then
    out=$results/continual.replay what="with a $replay_demos-demo replay buffer of every earlier task"
  else
    out=$results/continual what="no replay"
  fi
  python3 "$exp_root/bench/experiments/results.py" table --md "$out.md" --json "$out.json" \
    --title "Continual: one new component per new task, $what" \
    --note "$(exp_machine); \`bench/experiments/continual.sh\`, $((SECONDS - t0)) s wall for this invocation (cached runs cost nothing)." \
    --note "Stage 0: \`${config#$exp_root/}\` on $tasks ($demos demos each, $steps steps). Stage i adds task i of $added ($demos demos, $stage_steps steps of new-component adaptation). Each column: every task seen so far; training seeds $seeds; $episodes held-out episodes per task and seed; the mean row is over the tasks seen by then." \
    "${groups[@]}"
done
exp_plot_table "$results/continual.png" "Continual: mean over the tasks seen after each stage" \
  "no replay,replay of $replay_demos demos" \
  "$results/continual.json" "$results/continual.replay.json"
