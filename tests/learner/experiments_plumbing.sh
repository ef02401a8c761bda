#!/usr/bin/env bash
# The experiment scripts end to end at toy scale (a few dozen steps, a few episodes, CI configs,
# a private cache): they collect, train two seeds of FDP and DP, evaluate on held-out seeds,
# tabulate and plot; a second invocation trains nothing (every run is cached). Checks the
# plumbing, not the numbers.
#   experiments_plumbing.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
src=$1 build=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export FDP_BUILD_DIR=$build FDP_EXPERIMENT_CACHE=$work/cache RESULTS_DIR=$work/results
export TASKS=reach,button-press DEMOS=4 STEPS=40 EPISODES=2 SEEDS="1 2"
export FDP_CONFIG=$src/learner/configs/fdp_k4_ci.pbtxt DP_CONFIG=$src/learner/configs/dp_ci.pbtxt
"$src/bench/experiments/multitask.sh" > "$work/first.log" 2>&1 || { cat "$work/first.log"; exit 1; }
"$src/bench/experiments/topk.sh" >> "$work/first.log" 2>&1 || { cat "$work/first.log"; exit 1; }
for f in multitask.md multitask.json multitask.png topk.md topk.json; do
  [ -s "$RESULTS_DIR/$f" ] || { echo "FAIL: $f missing"; exit 1; }
done
/usr/bin/python3 - "$RESULTS_DIR" "$FDP_EXPERIMENT_CACHE" <<'PY'
import glob, json, os, sys
results, cache = sys.argv[1:]
m = json.load(open(os.path.join(results, "multitask.json")))
assert m["tasks"] == ["reach", "button-press"], m["tasks"]
for g in ("FDP K=4", "DP"):
    assert m["groups"][g]["mean"]["seeds"] == 2, m["groups"][g]
    for t in m["tasks"]:
        e = m["groups"][g][t]
        assert e["seeds"] == 2 and e["episodes_per_seed"] == 2 and 0 <= e["mean"] <= 1, e
# Every evaluation was on held-out seeds, disjoint from every demo's seed.
demo_seeds = set()
for r in glob.glob(os.path.join(cache, "evals", "*", "report.json")):
    rep = json.load(open(r))
    assert rep["held_out"] is True and rep["overlapping_seeds"] == {}, r
    for t in rep["tasks"]:
        for e in t["episodes_detail"]:
            assert e["seed"] >= 1000000, e
# Two training seeds: two different FDP checkpoints.
runs = [d for d in glob.glob(os.path.join(cache, "runs", "*")) if os.path.exists(d + "/done")]
assert len(runs) == 4, runs
t = json.load(open(os.path.join(results, "topk.json")))
assert sorted(t["groups"]) == ["top-1", "top-2", "top-3", "top-4"], t["groups"].keys()
md = open(os.path.join(results, "multitask.md")).read()
assert "| **mean over tasks** |" in md and "held-out" in md, md
print("tables ok")
PY
# Everything cached: a second run trains and evaluates nothing.
"$src/bench/experiments/multitask.sh" > "$work/second.log" 2>&1
if grep -E "\] (train|eval|collect) " "$work/second.log"; then echo "FAIL: re-ran cached work"; exit 1; fi
echo "experiments-plumbing-ok"
