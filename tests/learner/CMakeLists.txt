fdp_test(learner_tests SOURCES learner_test.cc DEPS fdp::learner TIMEOUT 600)
fdp_test(learner_image_tests SOURCES image_test.cc DEPS fdp::learner TIMEOUT 600)
target_compile_definitions(learner_tests PRIVATE FDP_LEARNER_BIN="$<TARGET_FILE:fdp_learner>"
  FDP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(learner_tests fdp_learner)

find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
fdp_test(learner_plot_tests SOURCES plots_test.cc DEPS fdp::learner ${OpenCV_LIBS})
target_include_directories(learner_plot_tests PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(learner_plot_tests PRIVATE FDP_LEARNER_BIN="$<TARGET_FILE:fdp_learner>"
  FDP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(learner_plot_tests fdp_learner)

# The README's first-session commands, as written (collect, train, eval, collect a new task,
# adapt with a new component): a few minutes.
add_test(NAME learner_readme_first_session
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/readme_first_session.sh ${PROJECT_SOURCE_DIR}/README.md
    ${PROJECT_BINARY_DIR})
set_tests_properties(learner_readme_first_session PROPERTIES
  PASS_REGULAR_EXPRESSION "readme-first-session-ok" ENVIRONMENT "OMP_NUM_THREADS=1" TIMEOUT 1200)

# The README's image-policy commands, as written (collect with frames, train, eval rendering).
add_test(NAME learner_readme_images
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/readme_images.sh ${PROJECT_SOURCE_DIR}/README.md
    ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
set_tests_properties(learner_readme_images PROPERTIES
  PASS_REGULAR_EXPRESSION "readme-images-ok" ENVIRONMENT "OMP_NUM_THREADS=1" TIMEOUT 900)

# The experiment scripts (bench/experiments/) at toy scale: files, held-out seeds, tables, cache.
add_test(NAME learner_experiments_plumbing
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/experiments_plumbing.sh ${PROJECT_SOURCE_DIR}
    ${PROJECT_BINARY_DIR})
set_tests_properties(learner_experiments_plumbing PROPERTIES
  PASS_REGULAR_EXPRESSION "experiments-plumbing-ok" TIMEOUT 900)

# The experiments' cache keys under concurrent sweeps (lib.sh's shared files written by rename).
add_test(NAME learner_experiments_lib
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/experiments_lib.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(learner_experiments_lib PROPERTIES
  PASS_REGULAR_EXPRESSION "experiments-lib-ok" TIMEOUT 300)

# The adaptation recipe on a user's own task spec loaded from a file (not shipped by the suite).
add_test(NAME learner_user_task
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/user_task.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
set_tests_properties(learner_user_task PROPERTIES
  PASS_REGULAR_EXPRESSION "user-task-ok" TIMEOUT 600)

fdp_scale_test_timeouts()  # FDP_SANITIZE: cmake/FdpHelpers.cmake
