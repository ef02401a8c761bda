#!/usr/bin/env bash
# Runs the README's "Image policies" block as written, in a fresh directory whose build/ and
# learner/ are this build's and this source tree's, and checks that the evaluation rendered
# frames for the image policy and ran on held-out seeds.
#   readme_images.sh README.md SOURCE_DIR BUILD_DIR
set -euo pipefail
readme=$1 src=$2 build=$3
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
ln -s "$build" "$work/build"
ln -s "$src/learner" "$work/learner"
awk '/^## Image policies/{on=1; next} /^## /{on=0} on && /^    [^ ]/' "$readme" |
  sed 's/^    //' > "$work/session.sh"
[ -s "$work/session.sh" ] || { echo "no commands under the README heading"; exit 1; }
echo "--- running:"; cat "$work/session.sh"
cd "$work"
OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} bash -euo pipefail session.sh 2>&1 | tee session.log
grep -q "images agentview_image 64x64" session.log || { echo "FAIL: training saw no frames"; exit 1; }
grep -q "64x64 frames" session.log || { echo "FAIL: evaluation rendered no frames"; exit 1; }
grep -q "initial states held-out" session.log || { echo "FAIL: evaluation not on held-out seeds"; exit 1; }
echo "readme-images-ok"
