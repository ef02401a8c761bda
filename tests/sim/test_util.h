#pragma once
// Helpers shared by the sim tests: temporary task directories with hand-written specs.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "sim_worker/suite.h"

namespace fdp::sim::testing {

// A fresh temporary directory holding copies of the suite's common/ MJCF includes.
inline std::string temp_task_dir(const std::string& tag) {
  namespace fs = std::filesystem;
  const fs::path dir =
      fs::temp_directory_path() / ("fdp_sim_" + tag + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  fs::copy(fs::path(default_tasks_dir()) / "common", dir / "common", fs::copy_options::recursive);
  return dir.string();
}

inline std::string write_file(const std::string& dir, const std::string& name,
                              const std::string& text) {
  const std::string path = dir + "/" + name;
  std::ofstream(path) << text;
  return path;
}

}  // namespace fdp::sim::testing
