#!/usr/bin/env bash
# Multitask (the paper's MetaWorld protocol on our suite): 6 tasks x 25 demos, FDP K=4 against a
# Diffusion Policy and a mixture-of-experts baseline (experts inside one network, SDP/MoDE
# style) with the same parameter count, several training seeds, 40 held-out episodes per task
# and seed, each checkpoint evaluated with DDPM-100 (Diffusion Policy's evaluation sampler) and
# with the configs' DDIM-10 (the serving default, 10x cheaper).
#   bench/experiments/multitask.sh   -> docs/results/multitask.{md,json,png} (DDPM-100),
#                                       docs/results/multitask.ddim.{md,json} (DDIM-10)
#   SEEDS="1 2 3 4 5" STEPS=8000 EPISODES=40 FDP_CONFIG=... DP_CONFIG=... MOE_CONFIG=... to
#   change the protocol; ARMS="fdp dp moe" (the default) picks the arms, e.g. ARMS=moe
#   RESULTS_DIR=out/moe to train and table one arm alone; MOE_CONFIG=none leaves the MoE arm out.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
exp_protocol
labels=() configs=()
for arm in ${ARMS:-fdp dp moe}; do
  case $arm in
    fdp) labels+=("FDP K=4") configs+=("${FDP_CONFIG:-$exp_root/learner/configs/fdp_k4.pbtxt}") ;;
    dp) labels+=("DP") configs+=("${DP_CONFIG:-$exp_root/learner/configs/dp.pbtxt}") ;;
    moe)
      moe_config=${MOE_CONFIG:-$exp_root/learner/configs/moe.pbtxt}
      [ "$moe_config" = none ] || { labels+=("MoE"); configs+=("$moe_config"); } ;;
    *) echo "multitask.sh: unknown arm '$arm' in ARMS (fdp, dp, moe)" >&2; exit 2 ;;
  esac
done
[ ${#configs[@]} -gt 0 ] || { echo "multitask.sh: ARMS='${ARMS:-}' names no arm" >&2; exit 2; }
out=$results/multitask
t0=$SECONDS
for s in $seeds; do
  for c in "${configs[@]}"; do in_background train_run "$c" "$data" "$steps" "$s" >/dev/null; done
done
wait
ddpm=(--sampler ddpm --denoising-steps 100)
for s in $seeds; do
  for c in "${configs[@]}"; do
    ckpt=$(train_run "$c" "$data" "$steps" "$s")
    in_background eval_run "$ckpt" "$tasks" "$episodes" "${ddpm[@]}" >/dev/null
    in_background eval_run "$ckpt" "$tasks" "$episodes" >/dev/null
  done
done
wait
# Per arm, its reports over the seeds (space-separated), for DDPM-100 and for DDIM-10.
groups_ddpm=() groups_ddim=() config_names=()
for c in "${configs[@]}"; do
  ddpm_reports="" ddim_reports=""
  for s in $seeds; do
    ckpt=$(train_run "$c" "$data" "$steps" "$s")
    ddpm_reports+=" $(eval_run "$ckpt" "$tasks" "$episodes" "${ddpm[@]}")"
    ddim_reports+=" $(eval_run "$ckpt" "$tasks" "$episodes")"
  done
  groups_ddpm+=("${ddpm_reports# }") groups_ddim+=("${ddim_reports# }")
  config_names+=("\`${c#$exp_root/}\`")
done
train_seconds=$(exp_train_seconds "$data" "$steps" "$seeds" "${configs[@]}")
n_seeds=$(echo $seeds | wc -w)
names=$(IFS=,; echo "${labels[*]}")
notes=(--note "$(exp_machine); \`bench/experiments/multitask.sh\`: $((SECONDS - t0)) s wall for this invocation (cached runs cost nothing); the training runs took $train_seconds s of wall time summed, two at a time on one thread each."
       --note "Configs: $(IFS=,; echo "${config_names[*]}" | sed 's/,/, /g'); $steps steps at the configs' batch; $n_seeds training seeds ($seeds); $demos demos per task collected from seeds 0..; evaluation seeds 1000000.. (held out), $episodes episodes per task and seed.")
table() {  # OUT.md OUT.json TITLE GROUP...
  local md=$1 json=$2 title=$3; shift 3
  local args=() i=0 g
  for g in "$@"; do
    # shellcheck disable=SC2086  # a group is a space-separated list of report paths
    args+=(--group "${labels[$i]}" $g)
    i=$((i + 1))
  done
  python3 "$exp_root/bench/experiments/results.py" table --md "$md" --json "$json" \
    --title "$title" "${notes[@]}" "${args[@]}"
}
table "$out.md" "$out.json" "Multitask: ${names//,/ vs } at the same parameter count (DDPM-100)" \
  "${groups_ddpm[@]}"
table "$out.ddim.md" "$out.ddim.json" \
  "Multitask: ${names//,/ vs } at the same parameter count (DDIM-10)" "${groups_ddim[@]}"
exp_plot_pooled "$out.png" "$names" "${groups_ddpm[@]}"
