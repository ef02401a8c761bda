# fdp_router: the router service. Owns encoder, normaliser, router MLP and the denoising loop;
# composes the scores of the actor processes over DDS.
fdp_library(router_service
  SOURCES component_registry.cc remote_score.cc reply_check.cc request.cc router_service.cc
  DEPS fdp::policy fdp::transport)
fdp_executable(fdp_router SOURCES main.cc DEPS fdp::router_service)
