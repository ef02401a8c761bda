# fdp_bench_sim: simulation, rendering and collection throughput; fdp_bench_sim_strategies:
# success of every scripted strategy over 50 seeds. bench/sim/run.sh writes both outputs to
# docs/bench_sim.md and docs/sim_strategies.md.
fdp_executable(fdp_bench_sim SOURCES bench_sim.cc DEPS fdp::sim)
fdp_executable(fdp_bench_sim_strategies SOURCES bench_strategies.cc DEPS fdp::sim)
