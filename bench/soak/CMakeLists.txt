# fdp_bench_soak: a launched graph under actor and router kills while clients keep asking.
# Output: docs/reliability.md (soak section).
if(NOT TARGET fdp::graph_test_support OR NOT TARGET fdp::sim_remote)
  return()
endif()
fdp_executable(fdp_bench_soak
  SOURCES bench_soak.cc
  DEPS fdp::launch_test_support fdp::graph_test_support fdp::sim_remote)
target_compile_definitions(fdp_bench_soak PRIVATE
  FDP_ROUTER_BIN="$<TARGET_FILE:fdp_router>" FDP_ACTOR_BIN="$<TARGET_FILE:fdp_actor>"
  FDP_LAUNCH_BIN="$<TARGET_FILE:fdp_launch>")
add_dependencies(fdp_bench_soak fdp_router fdp_actor fdp_launch)
