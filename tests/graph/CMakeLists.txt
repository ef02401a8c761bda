# Graph tests: fdp_router and fdp_actor processes over real DDS (both vendors, mixed).
fdp_library(graph_test_support
  SOURCES graph_harness.cc
  DEPS fdp::transport fdp::transport_test_support fdp::policy)
fdp_test(fdp_graph_test
  SOURCES graph_test.cc
  DEPS fdp::graph_test_support fdp::policy
  TIMEOUT 240)
target_compile_definitions(fdp_graph_test PRIVATE
  FDP_ROUTER_BIN="$<TARGET_FILE:fdp_router>" FDP_ACTOR_BIN="$<TARGET_FILE:fdp_actor>")
add_dependencies(fdp_graph_test fdp_router fdp_actor)

# What the router accepts from a client, in process.
fdp_test(fdp_graph_request_test SOURCES request_test.cc DEPS fdp::router_service TIMEOUT 60)

# Which score replies a step accepts, rule by rule (router_service/reply_check.h).
fdp_test(fdp_graph_reply_check_test SOURCES reply_check_test.cc DEPS fdp::router_service
  TIMEOUT 60)

# The router's reply checks in process, on replies the test hands it.
fdp_test(fdp_graph_remote_score_test
  SOURCES remote_score_test.cc
  DEPS fdp::router_service
  TIMEOUT 60)

# The in-process reference and fdp_ctl report checks of every distributed-evaluation test.
if(TARGET fdp::learner)
  fdp_library(eval_test_support
    SOURCES eval_check.cc
    DEPS fdp::learner GTest::gtest)
endif()

# fdp_sim eval --policy router against the real graph vs the in-process evaluator.
if(TARGET fdp_sim AND TARGET fdp::learner AND TARGET fdp_ctl)
  fdp_test(fdp_graph_sim_test
    SOURCES sim_eval_test.cc
    DEPS fdp::graph_test_support fdp::eval_test_support
    TIMEOUT 300)
  target_compile_definitions(fdp_graph_sim_test PRIVATE
    FDP_ROUTER_BIN="$<TARGET_FILE:fdp_router>" FDP_ACTOR_BIN="$<TARGET_FILE:fdp_actor>"
    FDP_SIM_BIN="$<TARGET_FILE:fdp_sim>" FDP_CTL_BIN="$<TARGET_FILE:fdp_ctl>")
  add_dependencies(fdp_graph_sim_test fdp_router fdp_actor fdp_sim fdp_ctl)
  # The router-backed evaluation's --video is read back.
  find_package(OpenCV REQUIRED COMPONENTS core videoio)
  target_include_directories(fdp_graph_sim_test PRIVATE ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(fdp_graph_sim_test PRIVATE ${OpenCV_LIBS})
endif()

# Parameter streaming into a running graph (the learner's publisher against real processes).
if(TARGET fdp::learner)
  fdp_test(fdp_graph_streaming_test
    SOURCES streaming_test.cc
    DEPS fdp::graph_test_support fdp::learner fdp::actor
    TIMEOUT 240)
  target_compile_definitions(fdp_graph_streaming_test PRIVATE
    FDP_ROUTER_BIN="$<TARGET_FILE:fdp_router>" FDP_ACTOR_BIN="$<TARGET_FILE:fdp_actor>"
    FDP_LEARNER_BIN="$<TARGET_FILE:fdp_learner>" FDP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(fdp_graph_streaming_test fdp_router fdp_actor fdp_learner)

  # A secure graph: DDS-Security identities and permissions, signed parameter versions.
  fdp_test(fdp_graph_secure_test
    SOURCES secure_graph_test.cc
    DEPS fdp::graph_test_support fdp::learner
    TIMEOUT 300
    SERIAL)
  target_compile_definitions(fdp_graph_secure_test PRIVATE
    FDP_ROUTER_BIN="$<TARGET_FILE:fdp_router>" FDP_ACTOR_BIN="$<TARGET_FILE:fdp_actor>")
  add_dependencies(fdp_graph_secure_test fdp_router fdp_actor)
endif()

# fdp_ctl's commands against a real graph.
if(TARGET fdp_ctl)
  fdp_test(fdp_graph_ctl_test
    SOURCES ctl_test.cc
    DEPS fdp::graph_test_support
    TIMEOUT 180)
  target_compile_definitions(fdp_graph_ctl_test PRIVATE
    FDP_ROUTER_BIN="$<TARGET_FILE:fdp_router>" FDP_ACTOR_BIN="$<TARGET_FILE:fdp_actor>"
    FDP_CTL_BIN="$<TARGET_FILE:fdp_ctl>")
  add_dependencies(fdp_graph_ctl_test fdp_router fdp_actor fdp_ctl)
  # Makes fdp_ctl's forked child fail if it allocates before exec (not under ASan: its runtime
  # must come first and its allocator would not be the one replaced).
  if(NOT FDP_SANITIZE)
    add_library(fdp_alloc_after_fork MODULE alloc_after_fork.c)
    add_dependencies(fdp_graph_ctl_test fdp_alloc_after_fork)
    target_compile_definitions(fdp_graph_ctl_test PRIVATE
      FDP_ALLOC_AFTER_FORK="$<TARGET_FILE:fdp_alloc_after_fork>")
  endif()
endif()
