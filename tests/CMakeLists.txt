# Test support first, then one folder of tests per component.
add_library(fdp_test_main support/test_main.cc support/watchdog.cc)
add_library(fdp::test_main ALIAS fdp_test_main)
target_link_libraries(fdp_test_main PUBLIC GTest::gtest fdp::common Threads::Threads)
target_include_directories(fdp_test_main PUBLIC ${PROJECT_SOURCE_DIR})

# A folder of tests is built when the component it tests is (see FDP_ONLY, LibTorch).
set(fdp_tests_need_policy policy)
set(fdp_tests_need_learner learner)
set(fdp_tests_need_common common)
set(fdp_tests_need_data data)
set(fdp_tests_need_report report)
set(fdp_tests_need_sim sim)
set(fdp_tests_need_transport transport)
set(fdp_tests_need_graph router_service)
set(fdp_tests_need_deploy launcher)
set(fdp_tests_need_multihost router_service)
set(fdp_tests_need_actor actor)
set(fdp_tests_need_fuzz policy)
foreach(dir common policy learner data report sim transport graph actor deploy multihost fuzz)
  if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    continue()
  endif()
  if(NOT TARGET fdp::${fdp_tests_need_${dir}})
    continue()
  endif()
  add_subdirectory(${dir})
endforeach()

# Style: clang-format --dry-run -Werror over the tracked sources (needs git and clang-format).
find_program(FDP_CLANG_FORMAT clang-format)
find_program(FDP_GIT git)
if(FDP_CLANG_FORMAT AND FDP_GIT AND EXISTS ${PROJECT_SOURCE_DIR}/.git)
  add_test(NAME style_clang_format
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/style/check_format.sh ${PROJECT_SOURCE_DIR})
  set_tests_properties(style_clang_format PROPERTIES PASS_REGULAR_EXPRESSION "format-ok"
    TIMEOUT 120)
endif()

# Every program's exit convention and --version (common/program.h).
if(TARGET fdp_sim AND TARGET fdp_learner AND TARGET fdp_actor AND TARGET fdp_router AND
   TARGET fdp_ctl AND TARGET fdp_launch)
  add_test(NAME programs_exit_codes
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/programs/exit_codes.sh ${PROJECT_BINARY_DIR}
            ${PROJECT_SOURCE_DIR}/README.md)
  set_tests_properties(programs_exit_codes PROPERTIES PASS_REGULAR_EXPRESSION "exit-codes-ok"
    TIMEOUT 120)
endif()
if(TARGET fdp_sim AND TARGET fdp_ctl)
  add_test(NAME programs_install
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/programs/install.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(programs_install PROPERTIES PASS_REGULAR_EXPRESSION "install-ok"
    TIMEOUT 300)
endif()

fdp_scale_test_timeouts()  # FDP_SANITIZE: cmake/FdpHelpers.cmake
