#!/usr/bin/env bash
# The experiment scripts end to end at toy scale (a few dozen steps, a few episodes, CI configs,
# a private cache): multitask, top-k, adaptation, component count, training length, continual
# and the router's picture collect, train (two seeds), adapt, evaluate on held-out seeds,
# tabulate and plot; a second invocation trains nothing (every run is cached), nor does a third
# on an empty cache (every run is archived). Checks the plumbing, not the numbers.
#   experiments_plumbing.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
src=$1 build=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export FDP_BUILD_DIR=$build FDP_EXPERIMENT_CACHE=$work/cache RESULTS_DIR=$work/results
export FDP_EXPERIMENT_ARCHIVE=$work/archive
export TASKS=reach,button-press DEMOS=4 STEPS=40 EPISODES=2 SEEDS="1 2"
export FDP_CONFIG=$src/learner/configs/fdp_k4_ci.pbtxt DP_CONFIG=$src/learner/configs/dp_ci.pbtxt
sed 's/^  batch_size: 64/  batch_size: 64\n  component_dropout: 0.5/' "$FDP_CONFIG" > "$work/dropout_ci.pbtxt"
export DROPOUT_CONFIG=$work/dropout_ci.pbtxt
sed -e 's/width: 181/width: 16/' -e 's/batch_size: 256/batch_size: 64/' \
  "$src/learner/configs/moe.pbtxt" > "$work/moe_ci.pbtxt"
export MOE_CONFIG=$work/moe_ci.pbtxt LAMBDAS="0 0.1"
export NEW_TASKS=drawer-close,door-close NEW_DEMOS=3 ADAPT_STEPS=20 KS="2 4"
export BASE_TASKS=reach,button-press ADDED_TASKS=pick-place,door-open STAGE_STEPS=20 REPLAY_DEMOS=2
run() { "$src/bench/experiments/$1" >> "$work/first.log" 2>&1 || { cat "$work/first.log"; exit 1; }; }
run multitask.sh
run topk.sh
run adaptation.sh
run components.sh
LENGTHS="40 60" SEEDS=1 run length.sh
run continual.sh
run router.sh
run specialisation.sh
for f in multitask.md multitask.json multitask.png topk.md topk.json topk.png adaptation.md \
  adaptation.json adaptation.png components.md components.json components.png length.md \
  length.json continual.md continual.json continual.replay.md continual.replay.json continual.png \
  router_heatmap_seed1.png router_weights_reach.png \
  specialisation.steps40.md specialisation.steps40.json \
  router_heatmap_lambda0.1_seed1.steps40.png; do
  [ -s "$RESULTS_DIR/$f" ] || { echo "FAIL: $f missing"; exit 1; }
done
/usr/bin/python3 - "$RESULTS_DIR" "$FDP_EXPERIMENT_CACHE" <<'PY'
import glob, json, os, sys
results, cache = sys.argv[1:]
m = json.load(open(os.path.join(results, "multitask.json")))
assert m["tasks"] == ["reach", "button-press"], m["tasks"]
for g in ("FDP K=4", "DP", "MoE"):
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
def spec(d):
    return dict(l.split(" ", 1) for l in open(d + "/spec").read().splitlines()[1:] if " " in l)
runs = [d for d in glob.glob(os.path.join(cache, "runs", "*")) if os.path.exists(d + "/done")]
trains = [d for d in runs if open(d + "/spec").readline().strip() == "train"]
# multitask: 3 methods x 2 seeds; top-k's dropout arm: 1; K=2: 2 seeds; length 60 steps: 1;
# specialisation: λ = 0.1 x 2 seeds (λ = 0 is multitask's FDP).
assert len(trains) == 12, trains
adapts = [spec(d) for d in runs if open(d + "/spec").readline().strip() == "adapt"]
# adaptation: (5 modes + 2 with replay) x 2 seeds; continual: 2 stages x 2 arms x 2 seeds.
assert len(adapts) == 22, adapts
assert sorted({a["mode"] for a in adapts}) == sorted(
    ["router", "router+encoder", "new-component", "new-component+encoder", "full"]), adapts
assert sum(1 for a in adapts if a["replay"]) == 8, adapts
t = json.load(open(os.path.join(results, "topk.json")))
assert sorted(t["groups"]) == sorted([f"top-{k}{arm}" for k in range(1, 5)
                                      for arm in ("", ", dropout 0.5")]), t["groups"].keys()
a = json.load(open(os.path.join(results, "adaptation.json")))
assert a["tasks"] == ["drawer-close", "door-close"], a["tasks"]
assert len(a["groups"]) == 8 and all(g["mean"]["seeds"] == 2 for g in a["groups"].values()), a
assert "new-component, replay 2" in a["groups"], a["groups"].keys()
assert "Trainable fraction" in open(os.path.join(results, "adaptation.md")).read()
c = json.load(open(os.path.join(results, "components.json")))
assert sorted(c["groups"]) == ["K=2", "K=4"], c["groups"].keys()
n = json.load(open(os.path.join(results, "length.json")))
assert len(n["groups"]) == 4, n["groups"].keys()
for arm in ("continual", "continual.replay"):
    s = json.load(open(os.path.join(results, arm + ".json")))
    assert list(s["groups"]) == ["stage 0 (K=4)", "stage 1 (K=5)", "stage 2 (K=6)"], s["groups"]
    assert s["tasks"] == ["reach", "button-press", "pick-place", "door-open"], s["tasks"]
    assert "door-open" not in s["groups"]["stage 1 (K=5)"], s["groups"]["stage 1 (K=5)"]
sp = json.load(open(os.path.join(results, "specialisation.steps40.json")))  # STEPS != 8000
assert sorted(sp["groups"]) == sorted([f"λ={l}{k}" for l in ("0", "0.1") for k in ("", ", top-2", ", top-1")]), sp["groups"]
assert "| 0.1 | " in open(os.path.join(results, "specialisation.steps40.md")).read()
md = open(os.path.join(results, "multitask.md")).read()
assert "| **mean over tasks** |" in md and "held-out" in md, md
print("tables ok")
PY
# Everything cached: a second run trains and evaluates nothing.
for e in multitask.sh adaptation.sh continual.sh specialisation.sh; do
  "$src/bench/experiments/$e" >> "$work/second.log" 2>&1
done
if grep -E "\] (train|adapt|eval|collect) " "$work/second.log"; then echo "FAIL: re-ran cached work"; exit 1; fi
# A fresh machine (no cache, no checkpoints) with the archive: the tables come back the same and
# nothing trains or evaluates, until a plot asks for a checkpoint (router.sh's episode weights):
# then exactly that run trains again.
mkdir "$work/before"
cp "$RESULTS_DIR"/{multitask,adaptation,continual,specialisation.steps40}.json "$work/before/"
rm -rf "$FDP_EXPERIMENT_CACHE"
for e in multitask.sh adaptation.sh continual.sh specialisation.sh; do
  "$src/bench/experiments/$e" >> "$work/third.log" 2>&1 || { cat "$work/third.log"; exit 1; }
done
if grep -E "\] (train|adapt|eval) " "$work/third.log"; then echo "FAIL: re-ran archived work"; exit 1; fi
/usr/bin/python3 - "$work/before" "$RESULTS_DIR" <<'PY'
import json, os, sys
before, after = sys.argv[1:]
for f in sorted(os.listdir(before)):
    a, b = (json.load(open(os.path.join(d, f))) for d in (before, after))
    assert a["groups"] == b["groups"], (f, a["groups"], b["groups"])
print("archive ok")
PY
# The budget counts every archived run once: 12 trainings, 22 adaptations, and the evaluations.
python3 "$src/bench/experiments/results.py" budget "$FDP_EXPERIMENT_ARCHIVE" > "$work/budget.md"
runs=$(find "$FDP_EXPERIMENT_ARCHIVE" -name done | wc -l)
grep -qE "^\| \*\*all\*\* \| \*\*$runs\*\* \|" "$work/budget.md" ||
  { cat "$work/budget.md"; echo "FAIL: budget should count the $runs archived runs"; exit 1; }
[ "$(awk -F'|' '/^\| train /{n += $3} END {print n}' "$work/budget.md")" = 12 ] ||
  { cat "$work/budget.md"; echo "FAIL: budget should count 12 trainings"; exit 1; }
[ "$(awk -F'|' '/^\| adapt /{n += $3} END {print n}' "$work/budget.md")" = 22 ] ||
  { cat "$work/budget.md"; echo "FAIL: budget should count 22 adaptations"; exit 1; }
"$src/bench/experiments/router.sh" >> "$work/fourth.log" 2>&1 || { cat "$work/fourth.log"; exit 1; }
[ "$(grep -cE "\] train " "$work/fourth.log")" = 1 ] || { cat "$work/fourth.log"; echo "FAIL: router.sh should train its one plotted run"; exit 1; }
if grep -E "\] (adapt|eval) " "$work/fourth.log"; then echo "FAIL: re-ran archived work"; exit 1; fi
echo "experiments-plumbing-ok"
