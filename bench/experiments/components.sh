#!/usr/bin/env bash
# Component count: FDP with K = 2..6 components of the shipped size (mlp width 128, depth 3: a
# fixed budget per component, so the total grows with K) on the multitask set, evaluated on
# held-out seeds. The paper finds success flat after K = 4.
#   bench/experiments/components.sh   -> docs/results/components.{md,json,png}
#   KS="2 3 4 5 6" SEEDS="1" to change the sweep
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
SEEDS=${SEEDS:-1} exp_protocol
ks=${KS:-2 3 4 5 6}
shipped=${FDP_CONFIG:-$exp_root/learner/configs/fdp_k4.pbtxt}
mkdir -p "$exp_cache/configs"
config_for() {  # K -> the shipped config with K copies of its component, in place (K=4: the
  local out=$exp_cache/configs/fdp_k$1.pbtxt  # shipped text, so multitask.sh's runs are reused)
  awk -v k="$1" '/^components /{ if (!n++) for (i = 0; i < k; i++) print; next } { print }' \
    "$shipped" > "$out.tmp"
  mv "$out.tmp" "$out"
  echo "$out"
}
t0=$SECONDS
for s in $seeds; do
  for k in $ks; do in_background train_run "$(config_for "$k")" "$data" "$steps" "$s" >/dev/null; done
done
wait
for s in $seeds; do
  for k in $ks; do
    in_background eval_run "$(train_run "$(config_for "$k")" "$data" "$steps" "$s")" "$tasks" "$episodes" >/dev/null
  done
done
wait
groups=() latency_rows=()
for k in $ks; do
  reports=()
  for s in $seeds; do reports+=("$(eval_run "$(train_run "$(config_for "$k")" "$data" "$steps" "$s")" "$tasks" "$episodes")"); done
  groups+=(--group "K=$k" "${reports[@]}")
done
out=$results/components
python3 "$exp_root/bench/experiments/results.py" table --md "$out.md" --json "$out.json" \
  --title "Component count: FDP with K = ${ks// /, } components of fixed size" \
  --note "$(exp_machine); \`bench/experiments/components.sh\`, $((SECONDS - t0)) s wall for this invocation (cached runs cost nothing)." \
  --note "\`${shipped#$exp_root/}\` with K copies of its component ($(grep -m1 '^components ' "$shipped" | sed 's/components //')); $steps steps at the config's batch; training seeds $seeds; $demos demos per task; $episodes held-out episodes per task and seed." \
  "${groups[@]}"
exp_plot_table "$out.png" "Component count: mean over tasks" "FDP with K components" "$out.json"
