# fdp_bench_learner: training steps/s of the shipped DP and FDP K=4 configs at batch 64 and
# 256, and the learner's memory over a long run. Output: docs/bench_learner.md.
fdp_executable(fdp_bench_learner SOURCES bench_learner.cc DEPS fdp::learner)
target_compile_definitions(fdp_bench_learner PRIVATE FDP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
