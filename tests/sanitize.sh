#!/usr/bin/env bash
# The whole test suite under AddressSanitizer and UndefinedBehaviorSanitizer (gcc): installs
# what the build needs, builds BUILD (default build-asan) with FDP_SANITIZE=ON and runs ctest
# there; ctest arguments pass through (e.g. -R graph_). Leak checking is off for the suite
# (LibTorch, OpenMP and the DDS libraries keep process-lifetime allocations); the fuzz targets
# (tests/fuzz/run.sh) check leaks on the inputs peers control.
#   tests/sanitize.sh [ctest args]      BUILD=... FDP_JOBS=... FDP_TEST_JOBS=...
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
status=0
ctest --test-dir "$build" -j "${FDP_TEST_JOBS:-2}" --output-on-failure --timeout 1800 "$@" || status=$?
echo "sanitize: build $((built - start)) s, tests $((SECONDS - built)) s, ctest status $status"
exit $status
