# Shared by the experiment scripts (sourced): demonstrations, training runs and evaluations,
# each cached by what defines it, so an interrupted sweep continues where it stopped.
#
#   collect_data TASK N [FLAGS]    -> path of N demos of TASK (seeds 0.., the collection range)
#   train_run CONFIG DATA STEPS SEED        -> checkpoint trained on DATA (comma-separated)
#   adapt_run BASE MODE DATA STEPS SEED [REPLAY]  -> adapted checkpoint
#   eval_run CKPT TASKS EPISODES [fdp_learner eval flags...]  -> evaluation report (JSON)
#   in_background CMD...           runs CMD with at most $FDP_EXPERIMENT_JOBS (2) at a time
#   exp_protocol                   the shared protocol's settings and datasets (see below)
#   exp_train_seconds DATA STEPS "SEEDS" CONFIG...  -> wall seconds of those finished runs, summed
#   exp_plot_pooled OUT.png "LABEL,..." "REPORTS..." ...  -> success plot, each group pooled
#   exp_plot_table OUT.png TITLE "LABEL,..." TABLE.json ...  -> the tables' mean row, their columns
#
# A run's key is a hash of what defines it: the config (comments aside), the datasets (by how
# they were collected: task, count, flags; a dataset from elsewhere by its bytes), the steps and
# seed (and the base run for adaptation; the run and flags for an evaluation), so the same
# run has the same key on any machine.
# Training resumes from its last checkpoint (fdp_learner --resume), and a finished run is
# marked done. Every run uses one thread, so two share the machine's two cores.
#
# The cache (out/experiments) holds checkpoints and does not outlive the machine; the archive
# (docs/results/runs, committed) keeps the light part of every finished run: its spec, wall
# seconds, metrics, the head of its log and, for an evaluation, its report. A run found in the
# archive is not run again: an evaluation is restored from it, and a training run is trained
# again only if something still needs its checkpoint (an evaluation or adaptation that is not
# archived, a plot). Keys leave the code out, as the cache's always did: after a change to how
# fdp trains or evaluates, delete the archived runs it invalidates (docs/results/runs/*/KEY).
set -euo pipefail
exp_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
exp_build=${FDP_BUILD_DIR:-$exp_root/build}
exp_cache=${FDP_EXPERIMENT_CACHE:-$exp_root/out/experiments}
exp_archive=${FDP_EXPERIMENT_ARCHIVE:-$exp_root/docs/results/runs}
exp_jobs=${FDP_EXPERIMENT_JOBS:-2}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
mkdir -p "$exp_cache/data" "$exp_cache/runs" "$exp_cache/evals"
fdp_sim=$exp_build/sim_worker/fdp_sim
fdp_learner=$exp_build/learner/fdp_learner

exp_log() { echo "[$(date -u +%T)] $*" >&2; }
exp_hash() { sha256sum | cut -c1-16; }
# Stdin to FILE by rename: sweeps running side by side rewrite the same small files (a dataset's
# recipe, a run's spec) while others read them, and a reader must never see one half-written.
exp_write() {
  local tmp=$1.tmp.$BASHPID
  cat > "$tmp" && mv -f "$tmp" "$1"
}
# Comma-separated dataset specs (PATH or PATH:N): a collected dataset by its recipe (PATH.key,
# written by collect_data; collection is seeded), any other by its contents.
exp_data_hash() {
  local spec path
  for spec in ${1//,/ }; do
    echo "$spec" | sed 's/.*://; t; s/.*/all/'
    path=${spec%:[0-9]*}
    if [ -s "$path.key" ]; then cat "$path.key"; else sha256sum "$path" | cut -c1-64; fi
  done | exp_hash
}

# What a checkpoint is: the key of the run that trained it (the same on every machine), or the
# bytes of one from elsewhere.
exp_checkpoint_id() {
  local dir
  dir=$(dirname "$1")
  if [ "$(dirname "$dir")" = "$exp_cache/runs" ]; then echo "run $(basename "$dir")"
  else sha256sum "$1" | cut -c1-64; fi
}

# A config without its comments and blank lines: what defines the policy.
exp_config_text() { sed -e 's/#.*//' -e '/^[[:space:]]*$/d' "$1"; }

collect_data() {  # TASK N [fdp_sim collect flags, e.g. --images 48x48]
  local task=$1 n=$2; shift 2
  local tag=""
  [ $# -gt 0 ] && tag=-$(echo "$*" | tr -c 'a-zA-Z0-9\n' '_')
  local out=$exp_cache/data/$task-$n$tag.hdf5
  echo "collect $task $n $*" | exp_write "$out.key"
  if [ ! -s "$out" ]; then
    exp_log "collect $task x $n $*"
    "$fdp_sim" collect --task "$task" --episodes "$n" --out "$out" --threads 1 "$@" > "$out.log" 2>&1
  fi
  echo "$out"
}

# Runs "$@" once for directory $dir. A lock (a directory naming its owner's pid) keeps
# concurrent sweeps from training the same run twice; a lock whose owner is gone (a killed
# sweep, a stopped session) is taken over, and the run resumes from what it left.
exp_once() {
  local dir=$1; shift
  mkdir -p "$dir"
  [ -e "$dir/done" ] && return 0
  if ! mkdir "$dir/lock" 2>/dev/null; then
    exp_log "waiting for $(basename "$dir") (another sweep runs it)"
    while [ -d "$dir/lock" ] && [ ! -e "$dir/done" ]; do
      if exp_lock_abandoned "$dir/lock"; then
        exp_log "taking over $(basename "$dir") from a sweep that is gone"
        rm -rf "$dir/lock"
        break
      fi
      sleep 10
    done
    [ -e "$dir/done" ] && return 0
    if ! mkdir "$dir/lock" 2>/dev/null; then exp_once "$dir" "$@"; return; fi
  fi
  echo "$BASHPID" > "$dir/lock/owner"
  trap "rm -rf '$dir/lock'" RETURN
  # Wall time over every attempt: an attempt that was stopped counts until its log's last write.
  if [ -s "$dir/attempt_started" ] && [ -e "$dir/log" ]; then
    echo $(($(stat -c %Y "$dir/log") - $(cat "$dir/attempt_started"))) >> "$dir/seconds_earlier"
  fi
  date +%s > "$dir/attempt_started"
  local t0=$SECONDS earlier=0 s
  if "$@" >> "$dir/log" 2>&1; then
    if [ -e "$dir/seconds_earlier" ]; then
      while read -r s; do earlier=$((earlier + s)); done < "$dir/seconds_earlier"
    fi
    echo $((earlier + SECONDS - t0)) > "$dir/seconds"
    rm -f "$dir/attempt_started"
    touch "$dir/done"
    exp_archive_store "$dir"
  else
    exp_log "FAILED: $* (log: $dir/log)"
    return 1
  fi
}

# A lock without an owner file is being taken right now; one whose owner is dead is abandoned.
exp_lock_abandoned() {
  local owner
  owner=$(cat "$1/owner" 2>/dev/null) || return 1
  [ -n "$owner" ] && ! kill -0 "$owner" 2>/dev/null
}

# The archive's copy of run DIR (runs/KEY or evals/KEY): spec (paths relative to the
# checkout), seconds, metrics, report and the first 64 KiB of the log; replaced atomically.
exp_archive_store() {
  local dir=$1 f
  local dest
  dest=$exp_archive/$(basename "$(dirname "$dir")")/$(basename "$dir")
  local tmp=$dest.tmp.$BASHPID
  rm -rf "$tmp"
  mkdir -p "$tmp"
  sed "s#$exp_root/##g" "$dir/spec" > "$tmp/spec"
  for f in seconds metrics.jsonl report.json; do
    if [ -e "$dir/$f" ]; then cp "$dir/$f" "$tmp/"; fi
  done
  if [ -e "$dir/log" ]; then head -c 65536 "$dir/log" > "$tmp/log"; fi
  touch "$tmp/done"
  rm -rf "$dest"
  mv "$tmp" "$dest"
}

# Fills run DIR from the archive if it holds that run: an evaluation is then done; a training
# or adaptation run is marked archived (its checkpoint is made only if asked for, by
# exp_checkpoint). Fails if the archive does not hold it.
exp_archive_restore() {
  local dir=$1 f
  local src
  src=$exp_archive/$(basename "$(dirname "$dir")")/$(basename "$dir")
  [ -e "$src/done" ] || return 1
  for f in seconds metrics.jsonl report.json log; do
    if [ -e "$src/$f" ]; then cp "$src/$f" "$dir/"; fi
  done
  if [ -e "$dir/report.json" ]; then touch "$dir/done"; else touch "$dir/archived"; fi
}

# Runs run DIR's recorded command (DIR/cmd, one argument per line) for real, after making the
# checkpoint it starts from (DIR/needs), if any.
exp_run_recorded() {
  local dir=$1 args
  [ -e "$dir/done" ] && return 0
  if [ -s "$dir/needs" ]; then exp_checkpoint "$(cat "$dir/needs")" > /dev/null || return 1; fi
  # What the archive restored belongs to the earlier run; this one writes its own.
  if [ -e "$dir/archived" ]; then rm -f "$dir/archived" "$dir/seconds" "$dir/metrics.jsonl" "$dir/log"; fi
  mapfile -t args < "$dir/cmd"
  exp_log "$(head -1 "$dir/spec") $(sed -n '2,9s/ /=/p' "$dir/spec" | tr '\n' ' ')-> $dir"
  exp_once "$dir" "${args[@]}"
}

# CKPT (a train_run or adapt_run result), trained now if the archive let it be skipped so far.
exp_checkpoint() {
  local ckpt=$1
  if [ ! -e "$ckpt" ]; then exp_run_recorded "$(dirname "$ckpt")" >&2; fi
  echo "$ckpt"
}

# A training or adaptation run in DIR with command "$@": recorded, then run unless the archive
# already holds it; prints the checkpoint's path.
exp_run() {
  local dir=$1; shift
  printf '%s\n' "$@" | exp_write "$dir/cmd"
  if [ ! -e "$dir/done" ] && ! exp_archive_restore "$dir"; then exp_run_recorded "$dir" >&2; fi
  echo "$dir/model.pb"
}

train_run() {  # CONFIG DATA STEPS SEED
  local config=$1 data=$2 steps=$3 seed=$4
  local key
  key=$( { exp_config_text "$config"; exp_data_hash "$data"; echo "train $steps $seed"; } | exp_hash)
  local dir=$exp_cache/runs/$key
  mkdir -p "$dir"
  printf 'train\nconfig %s\ndata %s\nsteps %s\nseed %s\n' "$config" "$data" "$steps" "$seed" \
    | exp_write "$dir/spec"
  exp_run "$dir" "$fdp_learner" train --config "$config" --data "$data" --steps "$steps" \
    --seed "$seed" --out "$dir/model.pb" --resume --metrics "$dir/metrics.jsonl" \
    --checkpoint-every 500 --val-every 500
}

adapt_run() {  # BASE MODE DATA STEPS SEED [REPLAY]
  local base=$1 mode=$2 data=$3 steps=$4 seed=$5 replay=${6:-}
  local key
  key=$( { exp_checkpoint_id "$base"; exp_data_hash "$data";
           [ -n "$replay" ] && exp_data_hash "$replay"; echo "adapt $mode $steps $seed"; } | exp_hash)
  local dir=$exp_cache/runs/$key
  mkdir -p "$dir"
  printf 'adapt\nbase %s\nmode %s\ndata %s\nreplay %s\nsteps %s\nseed %s\n' "$base" "$mode" \
    "$data" "$replay" "$steps" "$seed" | exp_write "$dir/spec"
  local args=(adapt --from "$base" --mode "$mode" --data "$data" --steps "$steps"
              --out "$dir/model.pb" --metrics "$dir/metrics.jsonl")
  [ -n "$replay" ] && args+=(--replay "$replay")
  echo "$base" | exp_write "$dir/needs"
  # Adaptation has no resume: an interrupted one starts again.
  exp_run "$dir" "$fdp_learner" "${args[@]}"
}

eval_run() {  # CKPT TASKS EPISODES [flags...]
  local ckpt=$1 tasks=$2 episodes=$3; shift 3
  local key
  key=$( { exp_checkpoint_id "$ckpt"; echo "eval $tasks $episodes $*"; } | exp_hash)
  local dir=$exp_cache/evals/$key
  mkdir -p "$dir"
  printf 'eval\ncheckpoint %s\ntasks %s\nepisodes %s\nflags %s\n' "$ckpt" "$tasks" "$episodes" \
    "$*" | exp_write "$dir/spec"
  if [ ! -e "$dir/done" ] && ! exp_archive_restore "$dir"; then
    exp_checkpoint "$ckpt" > /dev/null
    exp_log "eval $(basename "$(dirname "$ckpt")") on $tasks $*"
  fi
  exp_once "$dir" "$fdp_learner" eval --checkpoint "$ckpt" --task "$tasks" \
    --episodes "$episodes" --json "$dir/report.json" "$@"
  echo "$dir/report.json"
}

# The multitask protocol every experiment shares (docs/results/README.md), each part overridable
# from the environment: sets tasks, demos, steps, episodes, seeds, results and data (the
# datasets, collected if needed).
exp_protocol() {
  tasks=${TASKS:-reach,push,pick-place,drawer-open,door-open,button-press}
  demos=${DEMOS:-25}
  steps=${STEPS:-8000}
  episodes=${EPISODES:-40}
  seeds=${SEEDS:-1 2 3}
  results=${RESULTS_DIR:-$exp_root/docs/results}
  mkdir -p "$results"
  data=""
  local t
  for t in ${tasks//,/ }; do data="$data,$(collect_data "$t" "$demos")"; done
  data=${data#,}
}

# "commit, cores (CPU), date": the first line of every results file.
exp_machine() {
  echo "Commit $(git -C "$exp_root" rev-parse --short HEAD), $(getconf _NPROCESSORS_ONLN) cores ($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')), $(date -u +%F)"
}

in_background() {
  while [ "$(jobs -rp | wc -l)" -ge "$exp_jobs" ]; do wait -n || true; done
  "$@" &
}

exp_train_seconds() {  # DATA STEPS "SEEDS" CONFIG...
  local data=$1 steps=$2 seeds=$3; shift 3
  local total=0 s c d
  for s in $seeds; do
    for c in "$@"; do
      d=$(dirname "$(train_run "$c" "$data" "$steps" "$s")")
      total=$((total + $(cat "$d/seconds")))
    done
  done
  echo "$total"
}

exp_plot_pooled() {  # OUT.png "LABEL A,LABEL B" "reports of A" "reports of B" ...
  local png=$1 labels=$2; shift 2
  local pooled=() g f
  for g in "$@"; do
    f=${png%.png}.pooled${#pooled[@]}.json
    # shellcheck disable=SC2086  # a group is a space-separated list of report paths
    python3 "$exp_root/bench/experiments/results.py" pool "$f" $g
    pooled+=("$f")
  done
  "$fdp_learner" plot-success --json "$(IFS=,; echo "${pooled[*]}")" --labels "$labels" --out "$png"
  rm -f "${pooled[@]}"
}

exp_plot_table() {  # OUT.png TITLE "LABEL A,LABEL B" A.json B.json ...: tables from results.py
  local png=$1 title=$2 labels=$3; shift 3
  "$fdp_learner" plot-results --json "$(IFS=,; echo "$*")" --labels "$labels" --title "$title" \
    --out "$png"
}
