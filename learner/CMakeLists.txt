# fdp_learner: trains policies and samples from them. (Dataset training, adaptation and
# parameter streaming arrive with the learner issue.)
fdp_library(learner SOURCES toy_job.cc DEPS fdp::policy)
fdp_executable(fdp_learner SOURCES main.cc DEPS fdp::learner)
