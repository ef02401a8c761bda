fdp_test(learner_tests SOURCES learner_test.cc DEPS fdp::learner TIMEOUT 600)
target_compile_definitions(learner_tests PRIVATE FDP_LEARNER_BIN="$<TARGET_FILE:fdp_learner>"
  FDP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(learner_tests fdp_learner)

find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
fdp_test(learner_plot_tests SOURCES plots_test.cc DEPS fdp::learner ${OpenCV_LIBS})
target_include_directories(learner_plot_tests PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(learner_plot_tests PRIVATE FDP_LEARNER_BIN="$<TARGET_FILE:fdp_learner>"
  FDP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(learner_plot_tests fdp_learner)
