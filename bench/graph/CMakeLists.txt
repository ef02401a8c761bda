# fdp_bench_graph: the distributed graph against the in-process policy (latency, per-step
# messaging, batched throughput, memory) on every vendor mix. Output: docs/bench_graph.md.
fdp_executable(fdp_bench_graph
  SOURCES bench_graph.cc
  DEPS fdp::graph_test_support fdp::policy fdp::learner)
target_compile_definitions(fdp_bench_graph PRIVATE
  FDP_ROUTER_BIN="$<TARGET_FILE:fdp_router>" FDP_ACTOR_BIN="$<TARGET_FILE:fdp_actor>")
add_dependencies(fdp_bench_graph fdp_router fdp_actor)
