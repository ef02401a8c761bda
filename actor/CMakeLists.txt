# fdp_actor: one diffusion component in its own process, answering score requests over DDS.
fdp_library(actor
  SOURCES score_server.cc actor.cc
  DEPS fdp::policy fdp::transport)
fdp_executable(fdp_actor SOURCES main.cc DEPS fdp::actor)
