fdp_test(learner_tests SOURCES learner_test.cc DEPS fdp::learner TIMEOUT 600)
target_compile_definitions(learner_tests PRIVATE FDP_LEARNER_BIN="$<TARGET_FILE:fdp_learner>"
  FDP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(learner_tests fdp_learner)
