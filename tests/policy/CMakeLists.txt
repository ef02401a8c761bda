fdp_test(policy_unit_tests
  SOURCES schedule_test.cc composition_test.cc components_test.cc training_test.cc checkpoint_test.cc
    adaptation_test.cc kernels_test.cc
  DEPS fdp::policy)
# The learning test trains two small policies (about a minute on 2 cores).
fdp_test(policy_learning_tests SOURCES learning_test.cc DEPS fdp::policy TIMEOUT 600)
