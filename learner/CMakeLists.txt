# fdp_learner: trains policies from demonstration datasets, evaluates them offline and in the
# task suite (in process), and runs the synthetic multimodal job. (Adaptation from the command
# line and parameter streaming arrive with the learner issue.)
fdp_library(learner
  SOURCES toy_job.cc dataset_batches.cc train_job.cc sim_policy.cc
  DEPS fdp::policy fdp::data fdp::sim)
fdp_executable(fdp_learner SOURCES main.cc DEPS fdp::learner)
