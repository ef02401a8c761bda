# fdp_ctl: status, freeze / unfreeze, add / remove components and distributed evaluation of a
# running graph, over fdp::transport (no LibTorch, no MuJoCo; fdp::data for the training seeds).
fdp_library(ctl
  SOURCES graph_monitor.cc commands.cc eval_coordinator.cc
  DEPS fdp::common fdp::data fdp::report fdp::transport fdp::launcher)
fdp_executable(fdp_ctl SOURCES main.cc DEPS fdp::ctl)
