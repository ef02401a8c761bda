# Shared by every process: named loggers, errors, process start-up (threads, OpenBLAS), JSON.
find_package(BLAS REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
fdp_library(common
  SOURCES log.cc error.cc runtime_env.cc process_info.cc signals.cc atomic_file.cc json.cc program.cc progress.cc paths.cc isolated.cc
  DEPS spdlog::spdlog Threads::Threads nlohmann_json::nlohmann_json
  PRIVATE_DEPS ${BLAS_LIBRARIES})
# --version: the project version and the commit built, in a library of its own that only the
# programs link (fdp_executable), so a new commit relinks them and not every test. The header
# is regenerated at every build and rewritten only when the commit changes.
add_custom_target(fdp_version_header
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUT=${PROJECT_BINARY_DIR}/fdp_version.h
          -P ${PROJECT_SOURCE_DIR}/cmake/write_version.cmake
  BYPRODUCTS ${PROJECT_BINARY_DIR}/fdp_version.h
  COMMENT "" VERBATIM)
# An object library: its object goes into each program whatever the static libraries' order.
add_library(fdp_version OBJECT version.cc)
add_library(fdp::version ALIAS fdp_version)
target_include_directories(fdp_version PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
target_link_libraries(fdp_version PRIVATE spdlog::spdlog)
add_dependencies(fdp_version fdp_version_header)
target_compile_definitions(fdp_version PRIVATE FDP_VERSION="${PROJECT_VERSION}")
