#!/usr/bin/env bash
# Runs the README's "A first session with real tasks" block as written, in a fresh directory
# whose build/ is this build, and checks that its evaluation was on held-out seeds and that the
# adaptation to a task the base never saw (button-press, task id 9) worked.
#   readme_first_session.sh README.md BUILD_DIR
set -euo pipefail
readme=$1 build=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
ln -s "$build" "$work/build"
# The indented lines after the heading, up to the next heading.
awk '/^## A first session with real tasks/{on=1; next} /^## /{on=0} on && /^    [^ ]/' "$readme" |
  sed 's/^    //' > "$work/session.sh"
[ -s "$work/session.sh" ] || { echo "no commands under the README heading"; exit 1; }
echo "--- running:"; cat "$work/session.sh"
cd "$work"
OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} bash -euo pipefail session.sh 2>&1 | tee session.log
grep -q "initial states held-out" session.log || { echo "FAIL: evaluation not on held-out seeds"; exit 1; }
grep -qE "^adapt new-component: K=5" session.log || { echo "FAIL: no adapted 5-component policy"; exit 1; }
[ -s fdp5.pb ] || { echo "FAIL: fdp5.pb missing"; exit 1; }
[ -s reach.mp4 ] || { echo "FAIL: no video of the learned policy"; exit 1; }
[ -s success.png ] || { echo "FAIL: no success plot"; exit 1; }
echo "readme-first-session-ok"
