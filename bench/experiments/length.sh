#!/usr/bin/env bash
# Training length: the shipped FDP K=4 config on the multitask set trained for 8000 steps (the
# protocol's length, multitask.sh's run of the same seed) and for longer, each evaluated on
# held-out seeds with the config's DDIM-10 and with DDPM-100.
#   bench/experiments/length.sh   -> docs/results/length.{md,json}
#   LENGTHS="8000 24000" SEEDS="1" FDP_CONFIG=... to change the sweep
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
SEEDS=${SEEDS:-1} exp_protocol
config=${FDP_CONFIG:-$exp_root/learner/configs/fdp_k4.pbtxt}
lengths=${LENGTHS:-8000 24000}
variants=("" "--sampler ddpm --denoising-steps 100")
t0=$SECONDS
for s in $seeds; do
  for n in $lengths; do in_background train_run "$config" "$data" "$n" "$s" >/dev/null; done
done
wait
groups=()
for pass in run collect; do
  for n in $lengths; do
    for v in "${variants[@]}"; do
      reports=()
      for s in $seeds; do
        ckpt=$(train_run "$config" "$data" "$n" "$s")
        # shellcheck disable=SC2086  # a variant is several flags
        if [ $pass = run ]; then in_background eval_run "$ckpt" "$tasks" "$episodes" $v >/dev/null
        else reports+=("$(eval_run "$ckpt" "$tasks" "$episodes" $v)"); fi
      done
      [ $pass = collect ] && groups+=(--group "$n steps, ${v:-DDIM-10}" "${reports[@]}")
    done
  done
  wait
done
seconds=""
for n in $lengths; do
  for s in $seeds; do seconds="$seconds $n steps (seed $s): $(cat "$(dirname "$(train_run "$config" "$data" "$n" "$s")")/seconds") s;"; done
done
out=$results/length
python3 "$exp_root/bench/experiments/results.py" table --md "$out.md" --json "$out.json" \
  --title "Training length: FDP K=4, shipped config" \
  --note "$(exp_machine); \`bench/experiments/length.sh\`, $((SECONDS - t0)) s wall for this invocation (cached runs cost nothing). Training wall time, one thread:$seconds" \
  --note "\`${config#$exp_root/}\` (the LR schedule's cosine spans each run's length); training seeds $seeds; $demos demos per task; $episodes held-out episodes per task and seed." \
  "${groups[@]}"
