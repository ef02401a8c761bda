#!/usr/bin/env bash
# Visuomotor policies: FDP K=4 against a Diffusion Policy of the same parameter count, both
# seeing 64x64 frames of the workspace camera plus the hand position and gripper (the object poses and the
# goal ignored: learner/configs/fdp_k4_image.pbtxt, dp_image.pbtxt), on reach, button-press and
# push; demos collected with rendered frames (`fdp_sim collect --images 64x64 --camera
# workspace`), evaluated in
# closed loop on held-out seeds with the frames rendered as the configs say, with the configs'
# DDIM-10 and with DDPM-100 (Diffusion Policy's evaluation sampler).
#   bench/experiments/images.sh   -> docs/results/images.{md,json,png} (DDIM-10),
#                                    docs/results/images.ddpm.{md,json} (DDPM-100)
#   SEEDS="1 2 3" STEPS=8000 EPISODES=40 DEMOS=25 TASKS=... to change the protocol
#   CAMERA=front FDP_CONFIG=bench/experiments/configs/fdp_k4_image_front.pbtxt
#     DP_CONFIG=bench/experiments/configs/dp_image_front.pbtxt   another camera (the configs must
#     render the same one) -> docs/results/images.CAMERA.*; STEPS other than 8000 ->
#     docs/results/images[.CAMERA].stepsSTEPS.*
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
tasks=${TASKS:-reach,button-press,push}
demos=${DEMOS:-25}
steps=${STEPS:-8000}
episodes=${EPISODES:-40}
seeds=${SEEDS:-1}
size=${IMAGE_SIZE:-64x64}
camera=${CAMERA:-workspace}  # what the shipped configs render
collect_flags=(--images "$size")
# The tasks' own camera (front) was the first one measured: its data set carries no flag.
[ "$camera" != front ] && collect_flags+=(--camera "$camera")
results=${RESULTS_DIR:-$exp_root/docs/results}
mkdir -p "$results"
data=""
for t in ${tasks//,/ }; do data="$data,$(collect_data "$t" "$demos" "${collect_flags[@]}")"; done
data=${data#,}
fdp_config=${FDP_CONFIG:-$exp_root/learner/configs/fdp_k4_image.pbtxt}
dp_config=${DP_CONFIG:-$exp_root/learner/configs/dp_image.pbtxt}
out=$results/images
[ "$camera" != workspace ] && out=$out.$camera
[ "$steps" != 8000 ] && out=$out.steps$steps
t0=$SECONDS
for s in $seeds; do
  for c in "$fdp_config" "$dp_config"; do in_background train_run "$c" "$data" "$steps" "$s" >/dev/null; done
done
wait
ddpm=(--sampler ddpm --denoising-steps 100)
for s in $seeds; do
  for c in "$fdp_config" "$dp_config"; do
    ckpt=$(train_run "$c" "$data" "$steps" "$s")
    in_background eval_run "$ckpt" "$tasks" "$episodes" >/dev/null
    in_background eval_run "$ckpt" "$tasks" "$episodes" "${ddpm[@]}" >/dev/null
  done
done
wait
fdp=() dp=() fdp_ddpm=() dp_ddpm=()
for s in $seeds; do
  fdp+=("$(eval_run "$(train_run "$fdp_config" "$data" "$steps" "$s")" "$tasks" "$episodes")")
  dp+=("$(eval_run "$(train_run "$dp_config" "$data" "$steps" "$s")" "$tasks" "$episodes")")
  fdp_ddpm+=("$(eval_run "$(train_run "$fdp_config" "$data" "$steps" "$s")" "$tasks" "$episodes" "${ddpm[@]}")")
  dp_ddpm+=("$(eval_run "$(train_run "$dp_config" "$data" "$steps" "$s")" "$tasks" "$episodes" "${ddpm[@]}")")
done
train_seconds=$(exp_train_seconds "$data" "$steps" "$seeds" "$fdp_config" "$dp_config")
n_seeds=$(echo $seeds | wc -w)
notes=(--note "$(exp_machine); \`bench/experiments/images.sh\`: $((SECONDS - t0)) s wall for this invocation (cached runs cost nothing); the training runs took $train_seconds s of wall time summed, two at a time on one thread each."
       --note "Configs: \`${fdp_config#$exp_root/}\`, \`${dp_config#$exp_root/}\`: $size frames from the $camera camera, low-dim hand position and gripper only; $steps steps at the configs' batch; $n_seeds training seeds ($seeds); $demos demos per task collected from seeds 0..; evaluation seeds 1000000.. (held out), $episodes episodes per task and seed.")
python3 "$exp_root/bench/experiments/results.py" table --md "$out.md" --json "$out.json" \
  --title "Images: FDP K=4 vs DP at the same parameter count, $size frames ($camera camera) (DDIM-10)" "${notes[@]}" \
  --group "FDP K=4 (images)" "${fdp[@]}" --group "DP (images)" "${dp[@]}"
python3 "$exp_root/bench/experiments/results.py" table --md "$out.ddpm.md" --json "$out.ddpm.json" \
  --title "Images: FDP K=4 vs DP at the same parameter count, $size frames ($camera camera) (DDPM-100)" "${notes[@]}" \
  --group "FDP K=4 (images)" "${fdp_ddpm[@]}" --group "DP (images)" "${dp_ddpm[@]}"
exp_plot_pooled "$out.png" "FDP K=4 (images),DP (images)" "${fdp[*]}" "${dp[*]}"
