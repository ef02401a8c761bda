# fdp_bench_graph: the distributed graph against the in-process policy (latency, per-step
# messaging, batched throughput, memory) on every vendor mix. Output: docs/bench_graph.md.
fdp_executable(fdp_bench_graph
  SOURCES bench_graph.cc
  DEPS fdp::graph_test_support fdp::policy fdp::learner)
target_compile_definitions(fdp_bench_graph PRIVATE
  FDP_ROUTER_BIN="$<TARGET_FILE:fdp_router>" FDP_ACTOR_BIN="$<TARGET_FILE:fdp_actor>"
  FDP_SIM_BIN="$<TARGET_FILE:fdp_sim>")
add_dependencies(fdp_bench_graph fdp_router fdp_actor fdp_sim)

# fdp_bench_images: what images cost a served policy (encoder, payload, latency, router memory)
# against the low-dim policy. Output: docs/bench_images.md.
fdp_executable(fdp_bench_images
  SOURCES bench_images.cc
  DEPS fdp::graph_test_support fdp::policy)
target_compile_definitions(fdp_bench_images PRIVATE
  FDP_ROUTER_BIN="$<TARGET_FILE:fdp_router>" FDP_ACTOR_BIN="$<TARGET_FILE:fdp_actor>"
  FDP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(fdp_bench_images fdp_router fdp_actor)
