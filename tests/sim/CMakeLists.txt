# Tests of fdp::sim and fdp_sim (prefix sim_).
fdp_test(sim_task_test SOURCES task_test.cc DEPS fdp::sim TIMEOUT 120)
fdp_test(sim_env_test SOURCES env_test.cc DEPS fdp::sim TIMEOUT 120)
fdp_test(sim_strategy_test SOURCES strategy_test.cc DEPS fdp::sim TIMEOUT 300)
fdp_test(sim_render_test SOURCES render_test.cc DEPS fdp::sim TIMEOUT 120)
fdp_test(sim_runner_test SOURCES runner_test.cc DEPS fdp::sim TIMEOUT 120)
fdp_test(sim_protocol_test SOURCES protocol_test.cc DEPS fdp::sim TIMEOUT 120)
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs videoio)
target_include_directories(sim_render_test PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(sim_render_test PRIVATE ${OpenCV_LIBS})

# The CLI end to end: list, collect (with images), replay bit for bit, eval with JSON.
add_test(NAME sim_cli_tasks COMMAND fdp_sim tasks)
set_tests_properties(sim_cli_tasks PROPERTIES
  PASS_REGULAR_EXPRESSION "14 tasks.*peg-insert-side.*obj0_quat.*target_z")
set(cli_dir ${CMAKE_CURRENT_BINARY_DIR}/cli)
add_test(NAME sim_cli_collect_replay COMMAND sh -c
  "mkdir -p ${cli_dir} && rm -f ${cli_dir}/drawer.hdf5 && \
   $<TARGET_FILE:fdp_sim> collect --task drawer-open --episodes 3 --seed 7 --images 32x32 \
     --out ${cli_dir}/drawer.hdf5 && \
   $<TARGET_FILE:fdp_sim> replay ${cli_dir}/drawer.hdf5 --demo 2")
set_tests_properties(sim_cli_collect_replay PROPERTIES
  PASS_REGULAR_EXPRESSION "demo_2 \\(task drawer-open, strategy [a-z-]+, seed 9\\): [0-9]+ steps, reproduced bit for bit"
  ENVIRONMENT "OMP_NUM_THREADS=1" TIMEOUT 120)
add_test(NAME sim_cli_eval_json COMMAND sh -c
  "mkdir -p ${cli_dir} && $<TARGET_FILE:fdp_sim> eval --task button-press --episodes 3 \
     --policy scripted --json ${cli_dir}/eval.json && cat ${cli_dir}/eval.json")
set_tests_properties(sim_cli_eval_json PROPERTIES
  PASS_REGULAR_EXPRESSION "\"task\": ?\"button-press\".*\"success_rate\": ?1.*\"per_tag\""
  ENVIRONMENT "OMP_NUM_THREADS=1" TIMEOUT 120)
add_test(NAME sim_cli_tasks_sheet COMMAND sh -c
  "mkdir -p ${cli_dir} && rm -f ${cli_dir}/suite.png && \
   $<TARGET_FILE:fdp_sim> tasks --sheet ${cli_dir}/suite.png > /dev/null && \
   test -s ${cli_dir}/suite.png && echo sheet-ok")
set_tests_properties(sim_cli_tasks_sheet PROPERTIES PASS_REGULAR_EXPRESSION "sheet-ok" TIMEOUT 120)
add_test(NAME sim_cli_bad_task COMMAND fdp_sim eval --task no-such-task --episodes 1)
set_tests_properties(sim_cli_bad_task PROPERTIES WILL_FAIL TRUE)

# The router client against a scripted responder on real DDS, in process and through fdp_sim
# (domains 224-232).
if(TARGET fdp::sim_remote)
  fdp_test(sim_router_policy_test SOURCES router_policy_test.cc
    DEPS fdp::sim_remote GTest::gmock TIMEOUT 180)
  target_compile_definitions(sim_router_policy_test PRIVATE FDP_SIM_EXE="$<TARGET_FILE:fdp_sim>")
  add_dependencies(sim_router_policy_test fdp_sim)
endif()

fdp_scale_test_timeouts()  # FDP_SANITIZE: cmake/FdpHelpers.cmake
