#!/usr/bin/env bash
# The main job on one host: installs, builds, trains a small FDP (K = 4) and a same-budget DP
# baseline on the synthetic multimodal task, samples from both and prints how well each
# reproduces the known mode mixture. Writes the FDP checkpoint to out/toy_fdp.pb.
#   deploy/quickstart.sh [fdp_learner toy options, e.g. --steps 3000]
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${FDP_BUILD_DIR:-$here/build}
"$here/deploy/setup.sh" "$build"
mkdir -p "$here/out"
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
"$build/learner/fdp_learner" toy --out "$here/out/toy_fdp.pb" "$@"
