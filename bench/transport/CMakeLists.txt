# fdp_bench_transport: DDS round trips per vendor pair and the router's per-step fan-out,
# against fdp_transport_probe echo processes. Output committed in docs/bench_transport.md.
fdp_executable(fdp_bench_transport
  SOURCES bench_transport.cc
  DEPS fdp::transport fdp::transport_test_support fdp::common)
target_compile_definitions(fdp_bench_transport PRIVATE
  FDP_TRANSPORT_PROBE="$<TARGET_FILE:fdp_transport_probe>")
add_dependencies(fdp_bench_transport fdp_transport_probe)
