#!/usr/bin/env bash
# The adaptation recipe on a task the suite does not ship: a user's own task spec, loaded from a
# file (a reach variant with its own name, task id 14 and goal region). Collect demos of it, adapt
# a base trained on the suite's reach with a new component (replaying 2 reach demos), and evaluate
# both tasks on held-out seeds. Checks the plumbing at toy scale, not the success rate.
#   user_task.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
src=$1 build=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export OMP_NUM_THREADS=1
cp -r "$src/sim_worker/tasks" "$work/tasks"
sed -e 's/^name: "reach"/name: "my-reach"/' -e 's/^task_id: 0/task_id: 14/' \
    -e 's/lo: \[-0.2, 0.55, 0.05\]/lo: [-0.25, 0.5, 0.1]/' "$src/sim_worker/tasks/reach.pbtxt" \
    > "$work/tasks/my-reach.pbtxt"
grep -q 'name: "my-reach"' "$work/tasks/my-reach.pbtxt" && grep -q "task_id: 14" "$work/tasks/my-reach.pbtxt"
cd "$work"
sim=$build/sim_worker/fdp_sim learner=$build/learner/fdp_learner
"$sim" collect --task reach --episodes 3 --out reach.hdf5 > collect.log 2>&1
"$sim" collect --task "$work/tasks/my-reach.pbtxt" --episodes 3 --out mine.hdf5 >> collect.log 2>&1
"$learner" train --config "$src/learner/configs/fdp_k4_ci.pbtxt" --data reach.hdf5 --steps 30 \
  --out base.pb > train.log 2>&1
"$learner" adapt --from base.pb --mode new-component --data mine.hdf5 --replay reach.hdf5:2 \
  --steps 20 --out adapted.pb > adapt.log 2>&1 || { cat adapt.log; exit 1; }
grep -q "new task ids 14" adapt.log || { cat adapt.log; echo "FAIL: task 14 not taken as new"; exit 1; }
"$learner" eval --checkpoint adapted.pb --task "$work/tasks/my-reach.pbtxt,reach" --episodes 2 \
  --json report.json > eval.log 2>&1 || { cat eval.log; exit 1; }
/usr/bin/python3 - report.json <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
assert r["held_out"] is True and r["overlapping_seeds"] == {}, r["held_out"]
tasks = {t["task"]: t for t in r["tasks"]}
assert sorted(tasks) == ["my-reach", "reach"], sorted(tasks)
assert tasks["my-reach"]["task_id"] == 14 and tasks["my-reach"]["episodes"] == 2, tasks["my-reach"]
# The adapted policy ran on it in process (its router weights are reported per task).
assert any(k.startswith("router_weight.my-reach.") for k in r["metrics"]), r["metrics"].keys()
print("report ok")
PY
echo "user-task-ok"
