#pragma once
// Where a program finds the data it ships with (task specs, DDS profiles): an environment
// variable when set; else, for an installed program (<prefix>/bin/fdp_x), <prefix>/share/fdp/
// <name>; else the source tree the build came from (a build tree's programs read the sources).
#include <string>

namespace fdp::paths {

// The folder of the running executable; "" when /proc/self/exe cannot be read.
std::string executable_dir();

// `env` (if set and non-empty), else <executable_dir>/../share/fdp/<name> if it is a folder,
// else `source_tree`.
std::string data_dir(const char* env, const std::string& name, const std::string& source_tree);

}  // namespace fdp::paths
