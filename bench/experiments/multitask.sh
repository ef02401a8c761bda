#!/usr/bin/env bash
# Multitask (the paper's MetaWorld protocol on our suite): 6 tasks x 25 demos, FDP K=4 against a
# Diffusion Policy with the same parameter count, several training seeds, 40 held-out episodes
# per task and seed, each checkpoint evaluated with DDPM-100 (Diffusion Policy's evaluation
# sampler) and with the configs' DDIM-10 (the serving default, 10x cheaper).
#   bench/experiments/multitask.sh   -> docs/results/multitask.{md,json,png} (DDPM-100),
#                                       docs/results/multitask.ddim.{md,json} (DDIM-10)
#   SEEDS="1 2 3 4 5" STEPS=8000 EPISODES=40 FDP_CONFIG=... DP_CONFIG=... to change the protocol
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
exp_protocol
fdp_config=${FDP_CONFIG:-$exp_root/learner/configs/fdp_k4.pbtxt}
dp_config=${DP_CONFIG:-$exp_root/learner/configs/dp.pbtxt}
out=$results/multitask
t0=$SECONDS
for s in $seeds; do
  for c in "$fdp_config" "$dp_config"; do in_background train_run "$c" "$data" "$steps" "$s" >/dev/null; done
done
wait
ddpm=(--sampler ddpm --denoising-steps 100)
for s in $seeds; do
  for c in "$fdp_config" "$dp_config"; do
    ckpt=$(train_run "$c" "$data" "$steps" "$s")
    in_background eval_run "$ckpt" "$tasks" "$episodes" "${ddpm[@]}" >/dev/null
    in_background eval_run "$ckpt" "$tasks" "$episodes" >/dev/null
  done
done
wait
fdp=() dp=() fdp_ddim=() dp_ddim=()
for s in $seeds; do
  fdp+=("$(eval_run "$(train_run "$fdp_config" "$data" "$steps" "$s")" "$tasks" "$episodes" "${ddpm[@]}")")
  dp+=("$(eval_run "$(train_run "$dp_config" "$data" "$steps" "$s")" "$tasks" "$episodes" "${ddpm[@]}")")
  fdp_ddim+=("$(eval_run "$(train_run "$fdp_config" "$data" "$steps" "$s")" "$tasks" "$episodes")")
  dp_ddim+=("$(eval_run "$(train_run "$dp_config" "$data" "$steps" "$s")" "$tasks" "$episodes")")
done
train_seconds=$(exp_train_seconds "$data" "$steps" "$seeds" "$fdp_config" "$dp_config")
n_seeds=$(echo $seeds | wc -w)
notes=(--note "$(exp_machine); \`bench/experiments/multitask.sh\`: $((SECONDS - t0)) s wall for this invocation (cached runs cost nothing); the training runs took $train_seconds s of wall time summed, two at a time on one thread each."
       --note "Configs: \`${fdp_config#$exp_root/}\`, \`${dp_config#$exp_root/}\`; $steps steps at the configs' batch; $n_seeds training seeds ($seeds); $demos demos per task collected from seeds 0..; evaluation seeds 1000000.. (held out), $episodes episodes per task and seed.")
python3 "$exp_root/bench/experiments/results.py" table --md "$out.md" --json "$out.json" \
  --title "Multitask: FDP K=4 vs DP at the same parameter count (DDPM-100)" "${notes[@]}" \
  --group "FDP K=4" "${fdp[@]}" --group "DP" "${dp[@]}"
python3 "$exp_root/bench/experiments/results.py" table --md "$out.ddim.md" --json "$out.ddim.json" \
  --title "Multitask: FDP K=4 vs DP at the same parameter count (DDIM-10)" "${notes[@]}" \
  --group "FDP K=4" "${fdp_ddim[@]}" --group "DP" "${dp_ddim[@]}"
exp_plot_pooled "$out.png" "FDP K=4,DP" "${fdp[*]}" "${dp[*]}"
