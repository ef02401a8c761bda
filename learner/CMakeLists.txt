# fdp_learner: trains policies from demonstration datasets, evaluates them offline and in the
# task suite (in process), runs the synthetic multimodal job, and streams parameter versions to a
# running graph (--publish); draws PNG plots (plots.h).
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
fdp_library(learner
  SOURCES toy_job.cc dataset_batches.cc train_job.cc sim_policy.cc parameter_publisher.cc
          plots.cc
  DEPS fdp::policy fdp::data fdp::sim fdp::transport
  PRIVATE_DEPS ${OpenCV_LIBS})
target_include_directories(fdp_learner_lib PRIVATE ${OpenCV_INCLUDE_DIRS})
fdp_executable(fdp_learner
  SOURCES main.cc cli/toy.cc cli/train.cc cli/eval.cc cli/plots.cc
  DEPS fdp::learner)
