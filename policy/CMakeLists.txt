# The Factorized Diffusion Policy in process: networks, router, schedulers, composition,
# training, adaptation, checkpoints. No DDS. Public API: policy/policy.h.
fdp_library(policy
  SOURCES
    nn/stacked_layers.cc nn/kernels_generic.cc nn/kernels_avx2.cc
    components/component_stack.cc components/mlp_stack.cc components/moe_mlp_stack.cc
    components/unet1d_stack.cc
    encoder/observation_encoder.cc
    router/router.cc
    diffusion/noise_schedule.cc diffusion/sampler.cc
    train/optimizer.cc
    named_tensors.cc normaliser.cc model.cc checkpoint.cc config.cc policy.cc toy_task.cc
    single_component.cc
  DEPS fdp::common fdp::proto ${TORCH_LIBRARIES})
set_source_files_properties(nn/kernels_avx2.cc PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")
