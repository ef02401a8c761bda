# fdp_launch: starts, supervises and stops a graph of fdp processes described by a graph file
# (proto/fdp/graph.proto). The live-components gate listens to Statistics over fdp::transport.
if(NOT TARGET fdp::transport)
  add_subdirectory(${PROJECT_SOURCE_DIR}/transport ${PROJECT_BINARY_DIR}/transport)
endif()
fdp_library(launcher
  SOURCES graph_file.cc substitute.cc binaries.cc supervisor.cc
  DEPS fdp::common fdp::proto fdp::transport)
fdp_executable(fdp_launch SOURCES main.cc DEPS fdp::launcher)
