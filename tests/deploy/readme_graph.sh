#!/usr/bin/env bash
# Runs the README's two graph blocks as written — "Running a graph with the launcher and the
# control CLI" and "Serving a checkpoint as a graph of processes, by hand" — each in a fresh
# directory whose build/ and deploy/ are this build's and this source tree's, on a domain of its
# own. What the README assumes is made first and small: reach, push and button-press datasets
# (5 demos) and fdp.pb (the CI config, 5000 steps, as the first session leaves it). The one thing
# added to the blocks: after a line that starts a process in the background, the next line runs
# once `fdp_ctl status --json` shows what that process brings (a person would look first).
#   readme_graph.sh README.md SOURCE_DIR BUILD_DIR
set -euo pipefail
readme=$1 src=$2 build=$3
work=$(mktemp -d)
# Every process still running in a block's directory (background lines, and the actor
# fdp_ctl add-component starts) is stopped, whatever failed.
in_work() {
  local p
  for p in /proc/[0-9]*; do
    case "$(readlink "$p/cwd" 2> /dev/null)" in "$work"/*) echo "${p#/proc/}" ;; esac
  done
}
cleanup() {
  local pids
  pids=$(in_work)
  [ -n "$pids" ] && kill -INT $pids 2> /dev/null && sleep 2
  pids=$(in_work)
  [ -n "$pids" ] && kill -KILL $pids 2> /dev/null
  rm -rf "$work"
}
trap cleanup EXIT
export OMP_NUM_THREADS=1 FDP_LOG_LEVEL=warn FDP_PROGRESS=off FDP_DDS=fastdds
sim=$build/sim_worker/fdp_sim learner=$build/learner/fdp_learner ctl=$build/deploy/ctl/fdp_ctl

mkdir -p "$work/inputs"
(
  cd "$work/inputs"
  for t in reach push button-press; do
    "$sim" collect --task "$t" --episodes 5 --out "$t.hdf5" > /dev/null
  done
  mv button-press.hdf5 button.hdf5
  "$learner" train --data reach.hdf5,push.hdf5 --config "$src/learner/configs/fdp_k4_ci.pbtxt" \
    --out fdp.pb --steps 5000 --val-every 5000 > /dev/null
)

# The indented command lines under heading $1 (comments kept, they are shell comments).
block() {
  awk -v h="## $1" 'index($0, h) == 1 {on = 1; next} /^## /{on = 0} on && /^    [^ ]/' "$readme" |
    sed 's/^    //'
}

# A Python condition over the status object `s`, polled for up to 90 s.
cat > "$work/wait_for.sh" << EOF
wait_for() {
  for _ in \$(seq 1 90); do
    if "$ctl" status --json --listen-ms 700 |
      python3 -c "import json, sys; s = json.load(sys.stdin); sys.exit(0 if (\$1) else 1)"; then
      return 0
    fi
    sleep 0.3
  done
  echo "README block: waited 90 s for: \$1"; "$ctl" status; return 1
}
EOF

# Writes block $1 as a script into directory $2: background processes' pids are recorded (the
# cleanup stops them) and each is followed by a wait for what it brings.
prepare() {
  local heading=$1 dir=$2
  mkdir -p "$dir"
  ln -s "$build" "$dir/build"
  ln -s "$src/deploy" "$dir/deploy"
  ln -s "$src/learner" "$dir/learner"
  cp "$work"/inputs/*.hdf5 "$work"/inputs/fdp.pb "$dir/"
  : > "$dir/pids"
  {
    echo "source '$work/wait_for.sh'"
    block "$heading" | while IFS= read -r line; do
      case "$line" in
        *"&" | *"& done")
          # `cmd &` or `for ...; do cmd & done`: record every pid started.
          echo "${line/&/& echo \$! >> pids;}"
          case "$line" in
            *fdp_launch*)
              echo "wait_for 'len(s[\"routers\"]) >= 1 and s[\"live_components\"] >= 4 and len(s[\"workers\"]) >= 4'" ;;
            *fdp_router*) echo "wait_for 'len(s[\"routers\"]) >= 1 and s[\"live_components\"] >= 4'" ;;
            *"fdp_sim worker"*) echo "wait_for 'len(s[\"workers\"]) >= 1'" ;;
            *fdp_actor*) ;;  # the router, started next, waits for them
            *) echo "echo 'readme_graph.sh: no readiness rule for: $line'; exit 1" ;;
          esac
          ;;
        *) echo "$line" ;;
      esac
    done
  } > "$dir/block.sh"
  [ "$(grep -vc '^source' "$dir/block.sh")" -gt 2 ] || { echo "FAIL: no commands under '$heading'"; exit 1; }
}

run_block() {
  local dir=$1 domain=$2
  echo "--- running (domain $domain):"; cat "$dir/block.sh"
  (cd "$dir" && FDP_DDS_DOMAIN=$domain bash -euo pipefail block.sh > out.txt 2>&1) || {
    echo "FAIL: the block failed:"; cat "$dir/out.txt"; exit 1
  }
  cat "$dir/out.txt"
  # Stop what the block left running (the launcher drains its graph), before the next block.
  while read -r pid; do kill -INT "$pid" 2> /dev/null || true; done < "$dir/pids"
  for _ in $(seq 1 30); do
    alive=0
    while read -r pid; do kill -0 "$pid" 2> /dev/null && alive=1; done < "$dir/pids"
    [ $alive = 0 ] && break
    sleep 0.5
  done
}

launcher=$work/launcher
prepare "Running a graph with the launcher and the control CLI" "$launcher"
run_block "$launcher" 136
grep -q "initial states held-out" "$launcher/out.txt" || { echo "FAIL: fdp_ctl eval not on held-out seeds"; exit 1; }
python3 - "$launcher" << 'EOF'
import json, os, sys
d = sys.argv[1]
r = json.load(open(os.path.join(d, "eval.json")))
films = [e["video"] for t in r["tasks"] for e in t["episodes_detail"] if e["video"]]
tasks = [t["task"] for t in r["tasks"]]
assert tasks == ["reach", "push"], tasks
assert len(films) == 2, f"one film per task expected, the report names {films}"
for f in films:
    path = f if os.path.isabs(f) else os.path.join(d, f)
    head = open(path, "rb").read(8)
    assert head[4:8] == b"ftyp", f"{f} is not an mp4"
assert os.path.getsize(os.path.join(d, "fdp5.pb")) > 0
assert os.path.getsize(os.path.join(d, "success.png")) > 0
EOF
grep -qE "component 4.*(removed|stopped|drain)" "$launcher/out.txt" ||
  { echo "FAIL: remove-component 4 did not confirm"; exit 1; }

by_hand=$work/by_hand
prepare "Serving a checkpoint as a graph of processes, by hand" "$by_hand"
run_block "$by_hand" 137
[ "$(grep -c "initial states held-out" "$by_hand/out.txt")" = 2 ] ||
  { echo "FAIL: fdp_sim eval and fdp_ctl eval should both report held-out seeds"; exit 1; }
grep -q "trained steps 5000..5500" "$by_hand/out.txt" || { echo "FAIL: the resumed training"; exit 1; }
echo "readme-graph-ok"
