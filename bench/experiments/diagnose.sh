#!/usr/bin/env bash
# Why closed-loop success was low, measured: FDP K=4 trained on the multitask set (6 tasks x 25
# demos, 8000 steps at batch 256, one training seed) with the shipped config of before and
# with each observation change, each evaluated on held-out seeds with 8, 4 and 2 executed
# actions per chunk, and with DDPM-100 instead of DDIM-10 (the sampler the config names).
#   bench/experiments/diagnose.sh   -> docs/results/diagnosis.md (+ .json)
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
exp_protocol
configs="fdp_k4_baseline fdp_k4_floor_noprogress fdp_k4_floor fdp_k4_noprogress"
[ -n "${CONFIGS:-}" ] && configs=$CONFIGS
t0=$SECONDS
for c in $configs; do
  in_background train_run "$exp_root/bench/experiments/configs/$c.pbtxt" "$data" "$steps" 1 >/dev/null
done
wait
variants=("--execute 8" "--execute 4" "--execute 2" "--sampler ddpm --denoising-steps 100")
groups=()
for pass in run collect; do
  for c in $configs; do
    ckpt=$(train_run "$exp_root/bench/experiments/configs/$c.pbtxt" "$data" "$steps" 1)
    for v in "${variants[@]}"; do
      # shellcheck disable=SC2086  # a variant is several flags
      if [ $pass = run ]; then
        in_background eval_run "$ckpt" "$tasks" "$episodes" $v >/dev/null
      else
        groups+=(--group "$c, ${v//--/}" "$(eval_run "$ckpt" "$tasks" "$episodes" $v)")
      fi
    done
  done
  wait
done
mkdir -p "$results"
python3 "$exp_root/bench/experiments/results.py" table \
  --md "$results/diagnosis.md" --json "$results/diagnosis.json" \
  --title "Closed-loop diagnosis: observation features and executed actions" \
  --note "$(exp_machine); \`bench/experiments/diagnose.sh\`, $((SECONDS - t0)) s (cached runs count 0)." \
  --note "FDP K=4 (mlp width 128), $steps steps at batch 256, 1 training seed; $demos demos per task (seeds 0..); evaluation seeds 1000000.. (held out), $episodes per task." \
  "${groups[@]}"
