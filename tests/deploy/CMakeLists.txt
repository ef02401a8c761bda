# Launcher tests: graph files (parsing, checks, shipped graphs) in process; fdp_launch itself with
# real child processes (shell scripts as the binaries), and a real router + actor graph if built.
fdp_test(fdp_launch_graph_file_test
  SOURCES graph_file_test.cc
  DEPS fdp::launcher
  TIMEOUT 60)
target_compile_definitions(fdp_launch_graph_file_test PRIVATE
  FDP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

fdp_library(launch_test_support
  SOURCES launch_harness.cc
  DEPS fdp::common fdp::transport_test_support)

fdp_test(fdp_launch_test
  SOURCES launch_test.cc
  DEPS fdp::launch_test_support fdp::transport
  TIMEOUT 60)
target_compile_definitions(fdp_launch_test PRIVATE FDP_LAUNCH_BIN="$<TARGET_FILE:fdp_launch>")
add_dependencies(fdp_launch_test fdp_launch)

# A real graph: fdp_router and fdp_actor started by fdp_launch.
if(TARGET fdp_router AND TARGET fdp_actor AND TARGET fdp_ctl AND TARGET fdp_sim
   AND TARGET fdp::graph_test_support)
  fdp_test(fdp_launch_graph_test
    SOURCES launch_graph_test.cc
    DEPS fdp::launch_test_support fdp::graph_test_support
    TIMEOUT 300
    SERIAL)
  target_compile_definitions(fdp_launch_graph_test PRIVATE
    FDP_LAUNCH_BIN="$<TARGET_FILE:fdp_launch>" FDP_ROUTER_BIN="$<TARGET_FILE:fdp_router>"
    FDP_ACTOR_BIN="$<TARGET_FILE:fdp_actor>" FDP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    FDP_CTL_BIN="$<TARGET_FILE:fdp_ctl>")
  add_dependencies(fdp_launch_graph_test fdp_launch fdp_router fdp_actor fdp_ctl fdp_sim)
endif()

# fdp_ctl eval's coordinator against scripted simulation workers over real DDS.
if(TARGET fdp::ctl)
  fdp_test(fdp_ctl_eval_test SOURCES eval_coordinator_test.cc DEPS fdp::ctl fdp::transport
    TIMEOUT 120)
endif()

# The README's graph blocks as written (launcher + fdp_ctl, and by hand), on domains 136 / 137.
if(TARGET fdp_launch AND TARGET fdp_ctl AND TARGET fdp_sim AND TARGET fdp_learner)
  add_test(NAME deploy_readme_graph
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/readme_graph.sh ${PROJECT_SOURCE_DIR}/README.md
            ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
  # Serial: a router, five actors and four workers of its own on two cores.
  set_tests_properties(deploy_readme_graph PROPERTIES PASS_REGULAR_EXPRESSION "readme-graph-ok"
    TIMEOUT 900 RUN_SERIAL TRUE)
endif()

fdp_scale_test_timeouts()  # FDP_SANITIZE: cmake/FdpHelpers.cmake
