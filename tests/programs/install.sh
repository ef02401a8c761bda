#!/usr/bin/env bash
# `cmake --install` into a fresh prefix: the programs run from there, report their version,
# and read the task specs and DDS profiles installed beside them (not the source tree's).
#   tests/programs/install.sh BUILD_DIR
set -euo pipefail
build=$1
prefix=$(mktemp -d)
trap 'rm -rf "$prefix"' EXIT
cmake --install "$build" --prefix "$prefix" > "$prefix/install.log"
for p in fdp_sim fdp_learner fdp_actor fdp_router fdp_ctl fdp_launch; do
  [ -x "$prefix/bin/$p" ] || { echo "FAIL: $p not installed"; exit 1; }
  "$prefix/bin/$p" --version | grep -q "^$p " || { echo "FAIL: $p --version"; exit 1; }
done
for f in share/fdp/tasks/reach.pbtxt share/fdp/tasks/common/scene_world.xml \
         share/fdp/dds/cyclonedds_loopback.xml share/fdp/configs/fdp_k4.pbtxt \
         share/fdp/graphs/one_host.pbtxt share/doc/fdp/LICENSE; do
  [ -f "$prefix/$f" ] || { echo "FAIL: $f not installed"; exit 1; }
done
cd "$prefix"  # nowhere near the sources
unset FDP_TASKS_DIR FDP_DDS_PROFILE_DIR
"$prefix/bin/fdp_sim" tasks | head -1 | grep -q "tasks in $prefix/share/fdp/tasks" ||
  { echo "FAIL: installed fdp_sim does not read the installed tasks:"; "$prefix/bin/fdp_sim" tasks | head -1; exit 1; }
"$prefix/bin/fdp_sim" eval --task reach --episodes 1 > eval.txt
grep -q "^reach " eval.txt || { echo "FAIL: installed fdp_sim eval"; cat eval.txt; exit 1; }
# A broken installed profile is the one read (the error names its installed path).
echo "not xml" > "$prefix/share/fdp/dds/cyclonedds_loopback.xml"
if "$prefix/bin/fdp_ctl" status --dds cyclonedds --dds-profile loopback --listen-ms 100 \
     --domain 197 > status.txt 2>&1; then
  echo "FAIL: a broken installed profile was not read"; cat status.txt; exit 1
fi
grep -q "$prefix/share/fdp/dds" status.txt || { echo "FAIL: error does not name the installed profile"; cat status.txt; exit 1; }
echo "install-ok"
