# Multi-host tests: a graph spread over network-namespace "hosts" on this machine (needs root;
# skipped otherwise). The harness is shared with bench/multihost.
fdp_library(netns_test_support
  SOURCES netns.cc
  DEPS fdp::common)

if(TARGET fdp_ctl AND TARGET fdp_sim AND TARGET fdp_router AND TARGET fdp_launch AND TARGET fdp::learner)
  # A participant inside a namespace that prints what it hears (tests cannot join a namespace).
  fdp_executable(fdp_multihost_listener
    SOURCES listener_main.cc
    DEPS fdp::transport)

  fdp_test(fdp_multihost_test
    SOURCES multihost_test.cc
    DEPS fdp::netns_test_support fdp::graph_test_support fdp::eval_test_support
    TIMEOUT 150 SERIAL)
  target_compile_definitions(fdp_multihost_test PRIVATE
    FDP_LAUNCH_BIN="$<TARGET_FILE:fdp_launch>" FDP_CTL_BIN="$<TARGET_FILE:fdp_ctl>"
    FDP_SIM_BIN="$<TARGET_FILE:fdp_sim>" FDP_LISTENER_BIN="$<TARGET_FILE:fdp_multihost_listener>"
    FDP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(fdp_multihost_test fdp_launch fdp_ctl fdp_sim fdp_router fdp_actor
    fdp_multihost_listener)
endif()
