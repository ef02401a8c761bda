#!/usr/bin/env bash
# Fuzzes every target in tests/fuzz with libFuzzer under ASan and UBSan (Debian's clang), each
# for RUNS executions (default 1,000,000) starting from its committed corpus, and writes
# docs/fuzz.md (executions, time, result, date per target). A crasher is saved under
# tests/fuzz/crashes/<target>/; once fixed, copy it into tests/fuzz/corpus/<target>/ so ctest
# replays it (fuzz.<target>) in the default build from then on.
#   tests/fuzz/run.sh [TARGET...]        RUNS=... BUILD=... (default build-fuzz)
# MAX_SECONDS=S also stops each target after S seconds (libFuzzer's -max_total_time): the row
# then shows the executions reached, fewer than RUNS. JOBS=N runs N fuzzers on the target at
# once (libFuzzer's -jobs, sharing its corpus; RUNS/N each) and counts their executions together.
# The corpus grows in BUILD/corpus/<target> and a later run goes on from it. Every campaign is
# also recorded in docs/fuzz_ledger.tsv under a key naming the code it ran (tests/fuzz/ledger.py):
# fuzz.md's last column sums the campaigns on the code as it is, so 1,000,000 executions may be
# reached over several runs, and any change to that code starts the count again.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
build=${BUILD:-$here/build-fuzz}
runs=${RUNS:-1000000}
max_time=()
[ -z "${MAX_SECONDS:-}" ] || max_time=(-max_total_time="$MAX_SECONDS")
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(chunk_assembler signed_chunks checkpoint_module policy_config
  action_request score_request score_reply graph_file dataset_reader task_spec)
if ! command -v clang++ >/dev/null; then
  sudo=""; [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends clang
fi
flags="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -g"
cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DFDP_ONLY="data;report;sim_worker;policy" \
  -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DFDP_FUZZ=ON \
  -DCMAKE_C_FLAGS="$flags" -DCMAKE_CXX_FLAGS="$flags" > /dev/null
cmake --build "$build" -j "${FDP_JOBS:-$(nproc)}" --target "${targets[@]/#/fuzz_}"
export OMP_NUM_THREADS=1 ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1
export LSAN_OPTIONS=suppressions=$here/tests/fuzz/lsan.supp
report=$here/docs/fuzz.md ledger=$here/docs/fuzz_ledger.tsv
commit=$(git -C "$here" rev-parse --short HEAD)
stamp="$(date -u +%F), $commit"
python3 "$here/tests/fuzz/ledger.py" --self-test > /dev/null
rows=$build/rows.md
: > "$rows"
status=0
for t in "${targets[@]}"; do
  work=$build/corpus/$t crashes=$here/tests/fuzz/crashes/$t
  mkdir -p "$work" "$crashes"
  log=$build/fuzz_$t.log
  start=$SECONDS
  # libhdf5 (not instrumented) sizes metadata buffers by lengths read from the file before it
  # checks them against the file's end: up to 4 GiB is allocated and freed untouched, a larger
  # request fails and becomes an error the reader names. For its target neither is a finding;
  # memory actually used is still capped by -rss_limit_mb.
  # Under ASan such a 4 GiB allocation costs ~5 s (its shadow memory; 0.02 s without ASan), and
  # the reader does it twice (in the child that checks a file first, then itself), so requests
  # above 64 MiB fail at once (null, which libhdf5 reports as an error). 64 MiB is the reader's
  # largest buffer of its own (an image slab) and above what a fuzz input of ~20 KB may declare
  # (1100 times its size); a cap of 1 GiB left libhdf5's requests between them at ~1 s each
  # (a replay of 200 corpus inputs: 12 executions a second with 1 GiB, 46 with 64 MiB, 29 with
  # 128 or 256).
  # Its children crash in libhdf5 on 3% of inputs and each prints an ASan report:
  # unsymbolized (re-run a crasher to read its stack), and a small quarantine keeps the parent
  # small, as every input forks it.
  asan=$ASAN_OPTIONS extra=() timeout=10
  if [ "$t" = dataset_reader ]; then
    asan="$asan:allocator_may_return_null=1:max_allocation_size_mb=64:symbolize=0"
    asan="$asan:quarantine_size_mb=16"
    # Inputs on which libhdf5 loads a local heap without end are refused at the checking
    # child's memory limit (the harness's 64 MiB) after ~0.2 s under ASan, 20 times a common
    # input: the fuzzer gives slow inputs less of its time.
    extra=(-malloc_limit_mb=1000000 -entropic_scale_per_exec_time=1) timeout=120
  fi
  jobs=${JOBS:-1}
  [ "$jobs" -le 1 ] || extra+=(-jobs="$jobs" -workers="$jobs")
  rm -f "$build"/fuzz-*.log
  if (cd "$build" && ASAN_OPTIONS=$asan "$build/tests/fuzz/fuzz_$t" -runs=$((runs / jobs)) \
       -timeout=$timeout -rss_limit_mb=2048 -print_final_stats=1 "${extra[@]}" "${max_time[@]}" \
       -artifact_prefix="$crashes/" "$work" "$here/tests/fuzz/corpus/$t") > "$log" 2>&1; then
    result=ok
  else
    result="**failed** (see tests/fuzz/crashes/$t)"
    status=1
  fi
  # With JOBS each fuzzer writes its own log (fuzz-<job>.log) and the statistics are there (a
  # fuzzer stopped by a signal prints them twice: the last count of each log is its own).
  count() { sed -n 's/^stat::number_of_executed_units: *//p' "$1" | tail -1; }
  if [ "$jobs" -le 1 ]; then
    execs=$(count "$log")
  else
    execs=$(for f in "$build"/fuzz-*.log; do count "$f"; done | awk '{n += $1} END {print n}')
    cat "$build"/fuzz-*.log >> "$log"
  fi
  # The reports of children that died (the dataset reader's checking child): contained when
  # the fault is libhdf5's, a finding when it is in fdp's code (the containment would hide it).
  bin=$build/tests/fuzz/fuzz_$t
  if grep -q "ERROR: AddressSanitizer\|runtime error:" "$log"; then
    python3 "$here/tests/fuzz/child_reports.py" --self-test "$bin" > /dev/null
    if sorted=$(python3 "$here/tests/fuzz/child_reports.py" "$bin" "$log"); then
      [ "$result" != ok ] || result="ok; children's reports: $(echo "$sorted" | tail -1)"
    else
      result="**failed**: a sanitizer report in fdp code ($log)"
      status=1
    fi
    echo "$sorted" > "$build/reports_$t.txt"
  fi
  seconds=$((SECONDS - start))
  code=$(python3 "$here/tests/fuzz/ledger.py" key "$build" "$here" "$t" "$flags")
  options="ASAN_OPTIONS=$asan -runs=$((runs / jobs)) -timeout=$timeout -rss_limit_mb=2048"
  for o in "${extra[@]}" "${max_time[@]}"; do options+=" $o"; done
  if [ -n "${execs:-}" ]; then
    python3 "$here/tests/fuzz/ledger.py" add "$ledger" "$code" "$t" "$execs" "$seconds" \
      "$result" "$(date -u +%F)" "$commit" "$options"
  fi
  on_code=$(python3 "$here/tests/fuzz/ledger.py" total "$ledger" "$code" "$t") ||
    on_code="$on_code (and a failed campaign)"
  echo "| $t | ${execs:-?} | $seconds | $result | $stamp | $on_code (code $code) |" >> "$rows"
  echo "fuzz $t: ${execs:-?} executions, $result"
done
# The table keeps the latest row of every target: targets not run this time keep theirs.
{
  echo "# Fuzzing"
  echo
  echo "Machine: $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(nproc --all) cores."
  echo "Produced by \`tests/fuzz/run.sh\`: libFuzzer with ASan (leaks on) and UBSan (no recovery),"
  echo "RUNS executions per target (default 1,000,000), from the committed corpus and BUILD's; with"
  echo "JOBS=N, N fuzzers at once, their executions summed. A row stopped by MAX_SECONDS shows fewer."
  echo "The last column sums every campaign on the same code (fuzz_ledger.tsv: the key hashes the"
  echo "sources and headers the target was built from, the compiler and the sanitizer flags); a row"
  echo "from before the ledger has none."
  echo
  echo "| target | executions | seconds | result | date, commit | executions on this code |"
  echo "|---|---|---|---|---|---|"
  if [ -f "$report" ]; then
    grep '^| [a-z_]* | ' "$report" | grep -v '^| target ' | while IFS= read -r line; do
      name=$(echo "$line" | cut -d'|' -f2 | tr -d ' ')
      printf '%s\n' "${targets[@]}" | grep -qx "$name" && continue
      # A row from before the ledger has five cells.
      if [ "$(echo "$line" | tr -cd '|' | wc -c)" -eq 6 ]; then echo "$line — |"; else echo "$line"; fi
    done
  fi
  cat "$rows"
} > "$report.tmp"
mv "$report.tmp" "$report"
cat "$report"
exit $status
