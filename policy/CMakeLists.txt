# The Factorized Diffusion Policy in process: networks, router, schedulers, composition,
# training, adaptation, checkpoints. No DDS. Public API: policy/policy.h.
fdp_library(policy
  SOURCES
    nn/stacked_layers.cc
    components/component_stack.cc components/mlp_stack.cc components/unet1d_stack.cc
    encoder/observation_encoder.cc
    router/router.cc
    diffusion/noise_schedule.cc diffusion/sampler.cc
    train/optimizer.cc
    normaliser.cc model.cc checkpoint.cc config.cc policy.cc toy_task.cc
  DEPS fdp::common fdp::proto ${TORCH_LIBRARIES})
