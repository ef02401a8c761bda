# fdp::data: HDF5 demonstration datasets (robomimic / LIBERO layout) and the Diffusion Policy
# sequence sampler. Shared by fdp_sim (writes) and the learner (reads). No LibTorch.
find_package(HDF5 REQUIRED COMPONENTS C)
fdp_library(data
  SOURCES dataset.cc sequence_sampler.cc provenance.cc
  DEPS fdp::common fdp::proto
  PRIVATE_DEPS ${HDF5_C_LIBRARIES})
target_include_directories(fdp_data_lib PRIVATE ${HDF5_C_INCLUDE_DIRS})
target_compile_definitions(fdp_data_lib PRIVATE ${HDF5_C_DEFINITIONS})
