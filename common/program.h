#pragma once
// Every program's command line and exit convention, one place:
//   0  done;
//   2  bad input: an argument CLI11 refuses, or an fdp::InputError (a file, a config field, a
//      value) - printed as "program: message";
//   1  a runtime failure (anything else thrown, e.g. a DDS participant that cannot start, a
//      filesystem error) - printed the same way.
// `--version` prints "program VERSION (commit C)". Bodies may also return their own code (e.g.
// 1 for an evaluation that could not finish).
//
//   int main(int argc, char** argv) {
//     CLI::App app{"fdp_x: ..."};
//     ... options ...
//     return fdp::program::run(app, argc, argv, [&] { return do_it(); });
//   }
#include <CLI/CLI.hpp>
#include <functional>
#include <string>

namespace fdp::program {

inline constexpr int kBadInput = 2;
inline constexpr int kRuntimeFailure = 1;

// "0.1.0 (commit 1234abcd5678)"
std::string version();
int run(CLI::App& app, int argc, char** argv, const std::function<int()>& body);

}  // namespace fdp::program
