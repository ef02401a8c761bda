#!/usr/bin/env bash
# Adaptation (the paper's MetaWorld protocol on our suite): the multitask FDP K=4 base (6 tasks x
# 25 demos, multitask.sh's checkpoint of the same seed) adapted to 4 new tasks x 10 demos with
# each strategy, then evaluated on the new tasks and on the base's tasks (held-out seeds); and
# new-component and full again with a replay buffer of 5 demos of every base task.
#   bench/experiments/adaptation.sh   -> docs/results/adaptation.{md,json,png} (+ .base_tasks.json)
#   NEW_TASKS=... NEW_DEMOS=10 ADAPT_STEPS=3000 REPLAY_DEMOS=5 SEEDS="1" to change the protocol
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
SEEDS=${SEEDS:-1} exp_protocol
fdp_config=${FDP_CONFIG:-$exp_root/learner/configs/fdp_k4.pbtxt}
new_tasks=${NEW_TASKS:-drawer-close,door-close,window-open,button-press-topdown}
new_demos=${NEW_DEMOS:-10}
adapt_steps=${ADAPT_STEPS:-3000}
modes="router router+encoder new-component new-component+encoder full"
replay_modes="new-component full"
replay_demos=${REPLAY_DEMOS:-5}
new_data=""
for t in ${new_tasks//,/ }; do new_data="$new_data,$(collect_data "$t" "$new_demos")"; done
new_data=${new_data#,}
replay=""
for spec in ${data//,/ }; do replay="$replay,$spec:$replay_demos"; done
replay=${replay#,}
# arm MODE[+replay] SEED -> the adapted checkpoint
arm() {
  local base
  base=$(train_run "$fdp_config" "$data" "$steps" "$2")
  case $1 in
    *+replay) adapt_run "$base" "${1%+replay}" "$new_data" "$adapt_steps" "$2" "$replay" ;;
    *) adapt_run "$base" "$1" "$new_data" "$adapt_steps" "$2" ;;
  esac
}
arms="$modes $(for m in $replay_modes; do printf '%s+replay ' "$m"; done)"
t0=$SECONDS
for s in $seeds; do in_background train_run "$fdp_config" "$data" "$steps" "$s" >/dev/null; done
wait
for s in $seeds; do
  base=$(train_run "$fdp_config" "$data" "$steps" "$s")
  in_background eval_run "$base" "$new_tasks" "$episodes" >/dev/null
  for m in $arms; do in_background arm "$m" "$s" >/dev/null; done
done
wait
for s in $seeds; do
  for m in $arms; do in_background eval_run "$(arm "$m" "$s")" "$new_tasks,$tasks" "$episodes" >/dev/null; done
done
wait
# One table of new-task success (the base before adaptation beside each strategy), one of the
# base's tasks after adaptation, and each strategy's trainable fraction (from the adapt logs).
new_groups=(--group "base (no adaptation)") old_groups=(--group "base (no adaptation)")
for s in $seeds; do
  base=$(train_run "$fdp_config" "$data" "$steps" "$s")
  new_groups+=("$(eval_run "$base" "$new_tasks" "$episodes")")
  old_groups+=("$(eval_run "$base" "$tasks" "$episodes")")
done
fractions=()
for m in $arms; do
  label=${m/+replay/, replay $replay_demos}
  new_groups+=(--group "$label") old_groups+=(--group "$label")
  for s in $seeds; do
    ckpt=$(arm "$m" "$s")
    report=$(eval_run "$ckpt" "$new_tasks,$tasks" "$episodes")
    split=$(dirname "$report")
    python3 "$exp_root/bench/experiments/results.py" select "$split/new.json" "$report" "$new_tasks"
    python3 "$exp_root/bench/experiments/results.py" select "$split/old.json" "$report" "$tasks"
    new_groups+=("$split/new.json") old_groups+=("$split/old.json")
  done
  # "adapt MODE: T of N parameters trainable (P%)", logged by the policy.
  fractions+=("| $label | $(grep -o 'trainable ([0-9.]*%)' "$(dirname "$ckpt")/log" | head -1 | tr -d '()' | sed 's/trainable //') |")
done
out=$results/adaptation
note1="$(exp_machine); \`bench/experiments/adaptation.sh\`, $((SECONDS - t0)) s wall for this invocation (cached runs cost nothing)."
note2="Base: \`${fdp_config#$exp_root/}\` on $tasks ($demos demos each, $steps steps), training seeds $seeds. New tasks: $new_tasks, $new_demos demos each (seeds 0..), all four adapted at once for $adapt_steps steps, without replay of the base's data except in the 'replay $replay_demos' columns (the first $replay_demos demos of every base task mixed in). $episodes held-out episodes per task and seed."
python3 "$exp_root/bench/experiments/results.py" table --md "$out.md" --json "$out.json" \
  --title "Adaptation to 4 new tasks: success on the new tasks" --note "$note1" --note "$note2" \
  "${new_groups[@]}"
python3 "$exp_root/bench/experiments/results.py" table --md "$out.old.md" --json "$out.base_tasks.json" \
  --title "Adaptation to 4 new tasks: success on the base's tasks afterwards" --note "$note1" \
  "${old_groups[@]}"
{
  echo
  cat "$out.old.md" | sed 's/^# /## /'
  echo
  echo "## Trainable fraction of each strategy"
  echo
  echo "| strategy | trainable parameters |"
  echo "|---|---|"
  printf '%s\n' "${fractions[@]}"
} >> "$out.md"
rm -f "$out.old.md"
exp_plot_table "$out.png" "Adaptation to new tasks: mean over the new and over the base tasks" \
  "new tasks,base tasks afterwards" "$out.json" "$out.base_tasks.json"
