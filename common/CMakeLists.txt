# Shared by every process: named loggers, errors, process start-up (threads, OpenBLAS).
find_package(BLAS REQUIRED)
fdp_library(common
  SOURCES log.cc error.cc runtime_env.cc process_info.cc signals.cc atomic_file.cc
  DEPS spdlog::spdlog Threads::Threads
  PRIVATE_DEPS ${BLAS_LIBRARIES})
