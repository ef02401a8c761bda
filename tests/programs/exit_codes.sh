#!/usr/bin/env bash
# Every program's exit convention (common/program.h): --version exits 0 with the version and
# commit; bad input (a refused argument, a missing or malformed file, an unknown task) exits 2
# with "program: message" on stderr; a runtime failure exits 1. Then the README's "Reports,
# exit codes, versions" block as written (on an empty domain).
#   tests/programs/exit_codes.sh BUILD_DIR [README.md]
set -uo pipefail
build=$1 readme=${2:-}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0
# expect CODE PROGRAM_NAME STDERR_PATTERN -- COMMAND...
expect() {
  local code=$1 name=$2 pattern=$3
  shift 4
  "$@" > "$tmp/out" 2> "$tmp/err"
  local rc=$?
  # A runtime failure may have been logged rather than thrown: its code is what counts.
  if [ "$rc" != "$code" ] || { [ "$code" = 2 ] && ! grep -qE "^$name: $pattern" "$tmp/err"; } ||
     ! [ -s "$tmp/err" ]; then
    echo "FAIL: $* -> exit $rc (want $code), stderr:"
    sed 's/^/    /' "$tmp/err" | tail -5
    failures=$((failures + 1))
  fi
}
expect_version() {
  local name=$1 bin=$2
  local v
  v=$("$bin" --version)
  local rc=$?
  if [ $rc != 0 ] || ! [[ "$v" =~ ^$name\ [0-9]+\.[0-9]+\.[0-9]+\ \(commit\ [0-9a-f]{12}(-dirty)?\)$|^$name\ [0-9]+\.[0-9]+\.[0-9]+\ \(commit\ unknown\)$ ]]; then
    echo "FAIL: $bin --version -> exit $rc, '$v'"
    failures=$((failures + 1))
  fi
}

sim=$build/sim_worker/fdp_sim
learner=$build/learner/fdp_learner
actor=$build/actor/fdp_actor
router=$build/router_service/fdp_router
ctl=$build/deploy/ctl/fdp_ctl
launch=$build/deploy/launcher/fdp_launch
echo 'not a checkpoint' > "$tmp/bad.pb"
echo '{"tasks": [' > "$tmp/truncated.json"
echo 'process { name: "a" role: OTHER binary: "/bin/true" count: -1 }' > "$tmp/bad_graph.pbtxt"

for p in "fdp_sim $sim" "fdp_learner $learner" "fdp_actor $actor" "fdp_router $router" \
         "fdp_ctl $ctl" "fdp_launch $launch"; do
  set -- $p
  expect_version "$1" "$2"
  expect 2 "$1" ".+" -- "$2" --no-such-option
done

expect 2 fdp_sim "no task 'no-such-task'" -- "$sim" eval --task no-such-task --episodes 1
expect 2 fdp_sim ".*--episodes = many" -- "$sim" eval --task reach --episodes many
expect 2 fdp_sim "task suite: $tmp/none is not a directory" -- "$sim" --tasks-dir "$tmp/none" tasks
expect 2 fdp_learner "dataset $tmp/none.hdf5: no such file" -- \
  "$learner" train --data "$tmp/none.hdf5" --out "$tmp/x.pb" --steps 1
expect 2 fdp_learner "evaluation report $tmp/truncated.json: not valid JSON" -- \
  "$learner" plot-success --json "$tmp/truncated.json" --out "$tmp/x.png"
expect 2 fdp_actor "checkpoint $tmp/bad.pb" -- "$actor" --checkpoint "$tmp/bad.pb" --component 0
expect 2 fdp_router "checkpoint $tmp/bad.pb" -- "$router" --checkpoint "$tmp/bad.pb"
expect 2 fdp_launch "$tmp/bad_graph.pbtxt:1: process a: count must be >= 1" -- "$launch" "$tmp/bad_graph.pbtxt"
expect 2 fdp_ctl ".*--episodes" -- "$ctl" eval --tasks reach --episodes 0
# Runtime failures: an evaluation no worker ran; a component nobody serves.
expect 1 fdp_ctl ".+" -- "$ctl" eval --tasks reach --episodes 1 --wait-workers-ms 300 \
  --domain 197 --dds cyclonedds
"$ctl" freeze 3 --domain 197 --dds cyclonedds --timeout-ms 300 > /dev/null 2>&1
[ $? = 1 ] || { echo "FAIL: fdp_ctl freeze of a component nobody serves did not exit 1"; failures=$((failures + 1)); }

if [ -n "$readme" ]; then
  mkdir -p "$tmp/readme" && ln -s "$build" "$tmp/readme/build"
  awk '/^## Reports, exit codes, versions/{on=1; next} /^## /{on=0} on && /^    [^ ]/' "$readme" |
    sed 's/^    //' > "$tmp/readme/block.sh"
  if ! [ -s "$tmp/readme/block.sh" ]; then
    echo "FAIL: no commands under the README heading"
    failures=$((failures + 1))
  elif ! (cd "$tmp/readme" && FDP_DDS_DOMAIN=197 bash -euo pipefail block.sh > out.txt 2>&1) ||
       ! grep -q '"schema":"fdp.status"' "$tmp/readme/out.txt"; then
    echo "FAIL: the README block:"; cat "$tmp/readme/block.sh" "$tmp/readme/out.txt"
    failures=$((failures + 1))
  fi
fi

[ $failures = 0 ] && echo "exit-codes-ok"
exit $failures
