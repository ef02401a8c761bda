# fdp_bench_multihost: fdp_ctl eval throughput with 1, 2, 4 simulation workers on one host and
# across three network-namespace hosts. Output: docs/bench_eval.md (bench/multihost/run.sh).
if(TARGET fdp_ctl AND TARGET fdp_sim AND TARGET fdp_launch AND TARGET fdp::graph_test_support
   AND TARGET fdp::netns_test_support)
  fdp_executable(fdp_bench_multihost
    SOURCES bench_multihost.cc
    DEPS fdp::graph_test_support fdp::netns_test_support)
  target_compile_definitions(fdp_bench_multihost PRIVATE
    FDP_ROUTER_BIN="$<TARGET_FILE:fdp_router>" FDP_ACTOR_BIN="$<TARGET_FILE:fdp_actor>"
    FDP_SIM_BIN="$<TARGET_FILE:fdp_sim>" FDP_CTL_BIN="$<TARGET_FILE:fdp_ctl>"
    FDP_LAUNCH_BIN="$<TARGET_FILE:fdp_launch>" FDP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(fdp_bench_multihost fdp_router fdp_actor fdp_sim fdp_ctl fdp_launch)
endif()
