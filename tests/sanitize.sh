#!/usr/bin/env bash
# The whole test suite under AddressSanitizer and UndefinedBehaviorSanitizer (gcc): installs
# what the build needs, builds BUILD (default build-asan) with FDP_SANITIZE=ON and runs ctest
# there; ctest arguments pass through (e.g. -R graph_). Leak checking is off for the suite
# (LibTorch, OpenMP and the DDS libraries keep process-lifetime allocations); the fuzz targets
# (tests/fuzz/run.sh) check leaks on the inputs peers control.
# Test timeouts are 5x the plain build's (FDP_TIMEOUT_SCALE, cmake/FdpHelpers.cmake). Every run
# appends its ctest lines to BUILD/sanitize.log; RESUME=1 runs only the tests that have not
# passed in an earlier run in BUILD (by name, at whatever commit that run was), so a run stopped
# by the end of a session continues in the next. SANITIZE_LOG=FILE keeps the log elsewhere:
# docs/sanitize.log is the committed one, so a fresh machine resumes where the last one stopped.
#   tests/sanitize.sh [ctest args]      BUILD=... FDP_JOBS=... FDP_TEST_JOBS=... RESUME=1 SANITIZE_LOG=...
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${BUILD:-$here/build-asan}
start=$SECONDS
FDP_CMAKE_ARGS="-DFDP_SANITIZE=ON" "$here/deploy/setup.sh" "$build"
built=$SECONDS
# new_delete_type_mismatch=0: libfastrtps 2.9.1 as Debian builds it (statistics on) deletes a
# StatisticsReaderImpl-derived reader (64 bytes) through RTPSReader's sized delete (56 bytes)
# whenever a Fast DDS reader is deleted (found by this script on 2026-12-18); ASan cannot
# suppress it by library, so the check is off for our code too.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=0:abort_on_error=1:new_delete_type_mismatch=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
log=${SANITIZE_LOG:-$build/sanitize.log}
only=()
if [ "${RESUME:-0}" = 1 ] && [ -f "$log" ]; then
  # "12/361 Test  #12: NAME .....   Passed   1.23 sec" (a parameterised NAME has spaces).
  passed=$(sed -nE 's/.*Test +#[0-9]+: (.*[^ ]) +[.]+ +Passed +[0-9.]+ sec$/\1/p' "$log" | sort -u)
  todo=$(ctest --test-dir "$build" -N | sed -nE 's/^ *Test +#([0-9]+): (.*)$/\1\t\2/p' |
    awk -F'\t' 'NR == FNR { done[$0] = 1; next } !($2 in done) { printf "%s,", $1 }' \
      <(echo "$passed") -)
  if [ -z "$todo" ]; then
    echo "sanitize: every test has passed in $log"
    exit 0
  fi
  only=(-I "0,0,0,${todo%,}")
  echo "sanitize: resuming, $(echo "$passed" | grep -c .) tests passed before, $(echo "${todo%,}" | tr ',' '\n' | wc -l) to run"
fi
echo "== $(date -u +%FT%TZ) commit $(git -C "$here" rev-parse --short HEAD 2>/dev/null)" >> "$log"
set +e
ctest --test-dir "$build" -j "${FDP_TEST_JOBS:-2}" --output-on-failure --timeout 1800 \
  "${only[@]}" "$@" 2>&1 | tee -a "$log"
status=${PIPESTATUS[0]}
set -e
echo "sanitize: build $((built - start)) s, tests $((SECONDS - built)) s, ctest status $status" |
  tee -a "$log"
exit $status
