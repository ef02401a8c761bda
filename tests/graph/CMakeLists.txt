# Graph tests: fdp_router and fdp_actor processes over real DDS (both vendors, mixed).
fdp_library(graph_test_support
  SOURCES graph_harness.cc
  DEPS fdp::transport fdp::transport_test_support fdp::policy)
fdp_test(fdp_graph_test
  SOURCES graph_test.cc
  DEPS fdp::graph_test_support fdp::policy
  TIMEOUT 240)
target_compile_definitions(fdp_graph_test PRIVATE
  FDP_ROUTER_BIN="$<TARGET_FILE:fdp_router>" FDP_ACTOR_BIN="$<TARGET_FILE:fdp_actor>")
add_dependencies(fdp_graph_test fdp_router fdp_actor)
