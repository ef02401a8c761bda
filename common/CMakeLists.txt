# Shared by every process: named loggers, errors, process start-up (threads, OpenBLAS), JSON.
find_package(BLAS REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
fdp_library(common
  SOURCES log.cc error.cc runtime_env.cc process_info.cc signals.cc atomic_file.cc json.cc
  DEPS spdlog::spdlog Threads::Threads nlohmann_json::nlohmann_json
  PRIVATE_DEPS ${BLAS_LIBRARIES})
