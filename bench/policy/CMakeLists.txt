fdp_executable(bench_policy SOURCES bench_policy.cc DEPS fdp::policy)
