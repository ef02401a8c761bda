#!/usr/bin/env bash
# bench/experiments/lib.sh under concurrency: sweeps running side by side rewrite a dataset's
# recipe file while others hash it, and a reader that caught it half-written fell back to the
# file's bytes and gave the same adaptation run a second key (CI, 2026-12-18: continual.sh's
# two arms trained one stage twice). Every hash taken while the recipe is rewritten must agree.
#   experiments_lib.sh SOURCE_DIR
set -euo pipefail
work=$(mktemp -d)
stop_writer() { if [ -n "${writer:-}" ]; then kill "$writer" 2>/dev/null; wait "$writer" 2>/dev/null || true; fi; }
trap 'stop_writer; rm -rf "$work"' EXIT
export FDP_EXPERIMENT_CACHE=$work/cache FDP_EXPERIMENT_ARCHIVE=$work/archive
export FDP_BUILD_DIR=$work/no-build  # nothing may be collected: the dataset exists
source "$1/bench/experiments/lib.sh"
echo "stands in for an HDF5 file; only its recipe is hashed" > "$exp_cache/data/reach-4.hdf5"
path=$(collect_data reach 4)
want=$(exp_data_hash "$path")
( while true; do collect_data reach 4 > /dev/null; done ) &
writer=$!
differ=0
for _ in $(seq 300); do
  [ "$(exp_data_hash "$path")" = "$want" ] || differ=$((differ + 1))
done
stop_writer
writer=
[ "$differ" -eq 0 ] || { echo "FAIL: $differ of 300 hashes differ from $want"; exit 1; }
echo experiments-lib-ok
