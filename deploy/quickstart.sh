#!/usr/bin/env bash
# The main job on one host, end to end:
#   1. installs the Debian packages and builds (deploy/setup.sh);
#   2. collects scripted demonstrations for three tasks, and for a fourth, new one;
#   3. trains a small FDP (K = 4) on the three tasks;
#   4. launches the one-host graph (router, 4 actors, 4 simulation workers; fdp_launch) and
#      evaluates it (fdp_ctl eval) on held-out initial states (seeds from 1000000; the
#      demonstrations are from 0, and the table says whether any evaluated seed was trained on):
#      success table 1; the workers film each task's first episode (films/*.mp4);
#   5. while the graph keeps serving, adds a fifth actor for the new task and adapts with
#      new-component streaming to it (the router switches once the new actor serves);
#   6. evaluates again on all four tasks: success table 2; prints latency figures and plots.
# Everything goes to out/quickstart/ (logs, datasets, checkpoints, tables, PNG plots).
#   deploy/quickstart.sh                  (FDP_QS_EPISODES, FDP_QS_STEPS, FDP_DDS_DOMAIN tune it)
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${FDP_BUILD_DIR:-$here/build}
out=$here/out/quickstart
old_tasks=(reach push button-press)
new_task=door-open
demos=${FDP_QS_DEMOS:-30}
steps=${FDP_QS_STEPS:-6000}
adapt_steps=${FDP_QS_ADAPT_STEPS:-3000}
episodes=${FDP_QS_EPISODES:-20}
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
export FDP_DDS=${FDP_DDS:-fastdds}
export FDP_DDS_DOMAIN=${FDP_DDS_DOMAIN:-42}
export FDP_LOG_LEVEL=${FDP_LOG_LEVEL:-warn}
start=$(date +%s)
step() { printf '\n== [%4ds] %s\n' $(($(date +%s) - start)) "$*"; }

step "install and build ($build)"
"$here/deploy/setup.sh" "$build"
bin=$build
mkdir -p "$out"
cd "$out"

step "collect $demos demonstrations each: ${old_tasks[*]} (training) and $new_task (new task)"
for t in "${old_tasks[@]}" "$new_task"; do
  [ -f "$t.hdf5" ] || "$bin/sim_worker/fdp_sim" collect --task "$t" --episodes "$demos" --out "$t.hdf5"
done
data=$(printf '%s.hdf5,' "${old_tasks[@]}"); data=${data%,}
replay=$(printf '%s.hdf5:5,' "${old_tasks[@]}"); replay=${replay%,}

step "train FDP K=4 on ${old_tasks[*]} ($steps steps)"
rm -f metrics.jsonl
"$bin/learner/fdp_learner" train --data "$data" --config "$here/learner/configs/fdp_k4_ci.pbtxt" \
  --out fdp.pb --steps "$steps" --val-every 500 --checkpoint-every 1000 --metrics metrics.jsonl
"$bin/learner/fdp_learner" plot-loss --metrics metrics.jsonl --out loss.png

step "launch the one-host graph (fdp_launch deploy/graphs/one_host.pbtxt, domain $FDP_DDS_DOMAIN)"
"$bin/deploy/launcher/fdp_launch" "$here/deploy/graphs/one_host.pbtxt" --set checkpoint="$out/fdp.pb" \
  > launch.log 2>&1 &
launcher=$!
added=""
cleanup() {
  [ -n "$added" ] && "$bin/deploy/ctl/fdp_ctl" remove-component 4 > /dev/null 2>&1 || true
  kill -INT "$launcher" 2> /dev/null && wait "$launcher" 2> /dev/null || true
}
trap cleanup EXIT
# A figure of the graph's status (fdp_ctl status --json), as a Python expression over it: `s`.
status_of() {
  "$bin/deploy/ctl/fdp_ctl" status --json --listen-ms 500 |
    python3 -c "import json, sys; s = json.load(sys.stdin); print($1)"
}
for _ in $(seq 1 120); do
  [ "$(status_of 'len(s["workers"])')" = 4 ] && break
  kill -0 "$launcher" 2> /dev/null || { cat launch.log; echo "quickstart: the graph did not start" >&2; exit 1; }
  sleep 1
done
"$bin/deploy/ctl/fdp_ctl" status

tasks=$(IFS=,; echo "${old_tasks[*]}")
step "evaluate the graph: $tasks, $episodes episodes each, spread over the workers"
"$bin/deploy/ctl/fdp_ctl" eval --tasks "$tasks" --episodes "$episodes" --trained-on fdp.pb \
  --json eval_before.json --video-dir films | tee table_before.txt

step "add component 4 for $new_task while the graph serves (new-component, streamed)"
"$bin/deploy/ctl/fdp_ctl" add-component --checkpoint "$out/fdp.pb" --component 4 --await-parameters \
  --log actor4.log
added=yes
"$bin/learner/fdp_learner" adapt --from fdp.pb --mode new-component --data "$new_task.hdf5" \
  --replay "$replay" --out fdp5.pb --steps "$adapt_steps" --metrics metrics_adapt.jsonl \
  --publish --publish-every 250
for _ in $(seq 1 30); do
  [ "$(status_of 'any(r["statistics"].get("live_components") == 5 for r in s["routers"])')" = True ] && break
  sleep 1
done
"$bin/deploy/ctl/fdp_ctl" status | tee status_after.txt

step "evaluate again: $tasks,$new_task"
"$bin/deploy/ctl/fdp_ctl" eval --tasks "$tasks,$new_task" --episodes "$episodes" \
  --trained-on fdp5.pb --json eval_after.json | tee table_after.txt
"$bin/learner/fdp_learner" plot-success --json eval_before.json,eval_after.json \
  --labels "FDP K=4,K=5 (+ component 4)" --out success.png
"$bin/learner/fdp_learner" plot-weights --checkpoint fdp5.pb --task "$new_task" --out weights.png

step "done in $(($(date +%s) - start)) s"
echo "before adding the component:"; cat table_before.txt
echo "after:"; cat table_after.txt
echo "latency (router):"; grep -E '^  router' status_after.txt || true
echo "outputs in $out: loss.png success.png weights.png, films/*.mp4, eval_*.json, *.log"
