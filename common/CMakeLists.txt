# Shared by every process: named loggers, errors, process start-up (threads, OpenBLAS), JSON.
find_package(BLAS REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
fdp_library(common
  SOURCES log.cc error.cc runtime_env.cc process_info.cc signals.cc atomic_file.cc json.cc program.cc progress.cc
  DEPS spdlog::spdlog Threads::Threads nlohmann_json::nlohmann_json
  PRIVATE_DEPS ${BLAS_LIBRARIES})
# --version: the project version and the commit built (regenerated at every build, rewritten
# only when the commit changes).
add_custom_target(fdp_version_header
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUT=${PROJECT_BINARY_DIR}/fdp_version.h
          -P ${PROJECT_SOURCE_DIR}/cmake/write_version.cmake
  BYPRODUCTS ${PROJECT_BINARY_DIR}/fdp_version.h
  COMMENT "" VERBATIM)
add_dependencies(fdp_common_lib fdp_version_header)
set_source_files_properties(program.cc PROPERTIES
  COMPILE_DEFINITIONS FDP_VERSION="${PROJECT_VERSION}")
