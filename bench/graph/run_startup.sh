#!/bin/bash
# Start-up of the serving processes: seconds from exec to the "ready" line of fdp_router and
# of one fdp_actor, for a checkpoint of each shipped architecture (fdp_k4.pbtxt's mlp, its
# unet1d(64,128,256) variant: 351 MB with its training state, moe.pbtxt's moe_mlp, and
# fdp_k4_image.pbtxt's image encoder with mlp components), median of 5 starts each, against the
# 2 s target (the ratio). OPENBLAS_NUM_THREADS is set, as fdp_launch sets it
# for what it starts (otherwise each process re-executes itself once, ~0.6 s). Checkpoints are
# trained for 2 steps on a small dataset made here. docs/bench_startup.md keeps the latest.
# Usage: bench/graph/run_startup.sh [build dir]
set -euo pipefail
build=$(realpath "${1:-build}")
src=$(cd "$(dirname "$0")/../.." && pwd)
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 FDP_LOG_LEVEL=error FDP_PROGRESS=off
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$build/sim_worker/fdp_sim" collect --task reach --episodes 3 --out "$work/reach.hdf5" > /dev/null
"$build/sim_worker/fdp_sim" collect --task reach --episodes 3 --images 64x64 --camera workspace \
  --out "$work/reach_images.hdf5" > /dev/null
cp "$src/learner/configs/fdp_k4.pbtxt" "$work/mlp.pbtxt"
cp "$src/learner/configs/moe.pbtxt" "$work/moe.pbtxt"
cp "$src/learner/configs/fdp_k4_image.pbtxt" "$work/image.pbtxt"
sed 's/components { mlp { width: 128 depth: 3 } }/components { unet1d { down_dims: 64 down_dims: 128 down_dims: 256 } }/' \
  "$src/learner/configs/fdp_k4.pbtxt" > "$work/unet.pbtxt"
ready_after() {  # BIN ARGS... -> seconds to its ready line
  local log=$work/ready.log s e p
  s=$(date +%s.%N)
  "$@" --dds cyclonedds --domain "${FDP_BENCH_DOMAIN:-161}" > "$log" 2>&1 &
  p=$!
  until grep -q "^ready" "$log"; do
    kill -0 $p 2> /dev/null || { cat "$log" >&2; return 1; }
    sleep 0.02
  done
  e=$(date +%s.%N)
  kill -INT $p
  wait $p 2> /dev/null || true
  echo "$e - $s" | bc
}
median() { printf '%s\n' "$@" | sort -g | sed -n "$(( ($# + 1) / 2 ))p"; }
echo "# Start-up of the serving processes"
echo
echo "Machine: $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(nproc --all) cores (shared);"
echo "commit $(git -C "$src" rev-parse --short HEAD), $(date -u +'%Y-%m-%d %H:%M UTC'). \`bench/graph/run_startup.sh\`."
echo
echo "| checkpoint | size | fdp_router ready | vs 2 s | fdp_actor ready | vs 2 s |"
echo "|---|---|---|---|---|---|"
declare -A label=([mlp]="mlp K=4" [unet]="unet K=4" [moe]="moe_mlp K=1" [image]="image + mlp K=4")
for arch in mlp unet moe image; do
  data=$work/reach.hdf5
  [ "$arch" != image ] || data=$work/reach_images.hdf5
  "$build/learner/fdp_learner" train --config "$work/$arch.pbtxt" --data "$data" \
    --steps 2 --val-every 1000 --out "$work/$arch.pb" > /dev/null 2>&1
  r=() a=()
  for _ in 1 2 3 4 5; do
    r+=("$(ready_after "$build/router_service/fdp_router" --checkpoint "$work/$arch.pb")")
    # Component 1, or moe_mlp's one network (component 0).
    a+=("$(ready_after "$build/actor/fdp_actor" --checkpoint "$work/$arch.pb" \
      --component $([ "$arch" = moe ] && echo 0 || echo 1))")
  done
  mr=$(median "${r[@]}") ma=$(median "${a[@]}")
  printf '| %s | %s MB | %.2f s | %.2fx | %.2f s | %.2fx |\n' "${label[$arch]}" \
    "$(( $(stat -c %s "$work/$arch.pb") / 1000000 ))" "$mr" "$(echo "$mr / 2" | bc -l)" \
    "$ma" "$(echo "$ma / 2" | bc -l)"
done
