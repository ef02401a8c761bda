#!/usr/bin/env bash
# Adaptation (the paper's MetaWorld protocol on our suite): the multitask FDP K=4 base (6 tasks x
# 25 demos, multitask.sh's checkpoint of the same seed) adapted to 4 new tasks x 10 demos with
# each strategy, then evaluated on the new tasks and on the base's tasks (held-out seeds).
#   bench/experiments/adaptation.sh   -> docs/results/adaptation.{md,json}
#   NEW_TASKS=... NEW_DEMOS=10 ADAPT_STEPS=3000 SEEDS="1" to change the protocol
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
SEEDS=${SEEDS:-1} exp_protocol
fdp_config=${FDP_CONFIG:-$exp_root/learner/configs/fdp_k4.pbtxt}
new_tasks=${NEW_TASKS:-drawer-close,door-close,window-open,button-press-topdown}
new_demos=${NEW_DEMOS:-10}
adapt_steps=${ADAPT_STEPS:-3000}
modes="router router+encoder new-component new-component+encoder full"
new_data=""
for t in ${new_tasks//,/ }; do new_data="$new_data,$(collect_data "$t" "$new_demos")"; done
new_data=${new_data#,}
t0=$SECONDS
for s in $seeds; do in_background train_run "$fdp_config" "$data" "$steps" "$s" >/dev/null; done
wait
for s in $seeds; do
  base=$(train_run "$fdp_config" "$data" "$steps" "$s")
  in_background eval_run "$base" "$new_tasks" "$episodes" >/dev/null
  for m in $modes; do in_background adapt_run "$base" "$m" "$new_data" "$adapt_steps" "$s" >/dev/null; done
done
wait
for s in $seeds; do
  base=$(train_run "$fdp_config" "$data" "$steps" "$s")
  for m in $modes; do
    in_background eval_run "$(adapt_run "$base" "$m" "$new_data" "$adapt_steps" "$s")" \
      "$new_tasks,$tasks" "$episodes" >/dev/null
  done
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
for m in $modes; do
  new_groups+=(--group "$m") old_groups+=(--group "$m")
  for s in $seeds; do
    base=$(train_run "$fdp_config" "$data" "$steps" "$s")
    ckpt=$(adapt_run "$base" "$m" "$new_data" "$adapt_steps" "$s")
    report=$(eval_run "$ckpt" "$new_tasks,$tasks" "$episodes")
    split=$(dirname "$report")
    python3 "$exp_root/bench/experiments/results.py" select "$split/new.json" "$report" "$new_tasks"
    python3 "$exp_root/bench/experiments/results.py" select "$split/old.json" "$report" "$tasks"
    new_groups+=("$split/new.json") old_groups+=("$split/old.json")
  done
  # "adapt MODE: T of N parameters trainable (P%)", logged by the policy.
  fractions+=("| $m | $(grep -o 'trainable ([0-9.]*%)' "$(dirname "$ckpt")/log" | head -1 | tr -d '()' | sed 's/trainable //') |")
done
out=$results/adaptation
note1="$(exp_machine); \`bench/experiments/adaptation.sh\`, $((SECONDS - t0)) s wall for this invocation (cached runs cost nothing)."
note2="Base: \`${fdp_config#$exp_root/}\` on $tasks ($demos demos each, $steps steps), training seeds $seeds. New tasks: $new_tasks, $new_demos demos each (seeds 0..), all four adapted at once for $adapt_steps steps, no replay of the base's data. $episodes held-out episodes per task and seed."
python3 "$exp_root/bench/experiments/results.py" table --md "$out.md" --json "$out.json" \
  --title "Adaptation to 4 new tasks: success on the new tasks" --note "$note1" --note "$note2" \
  "${new_groups[@]}"
python3 "$exp_root/bench/experiments/results.py" table --md "$out.old.md" --json "$out.old.json" \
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
