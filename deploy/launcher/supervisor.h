#pragma once
// The mutable side of a graph: the processes of one host, started, watched, restarted and
// stopped. The description is GraphFile (graph_file.h).
//
// Lines on `out` (stdout) that tools and tests read:
//   started NAME.I pid P          every start, restarts included
//   exited NAME.I pid P STATUS    STATUS: "status N" or "signal N"
//   launched N processes          once every instance of this host has started once
//   [NAME.I] ...                  the instance's stdout; its stderr goes to `err` the same way
// Everything else (restarts with their back-off, gates, shutdown) is logged on "launch".
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "deploy/launcher/binaries.h"
#include "deploy/launcher/graph_file.h"

namespace fdp::launch {

struct LaunchOptions {
  std::string host;  // processes of this host are started
  BinaryLookup binaries;
  std::chrono::milliseconds grace{5000};  // SIGTERM .. SIGKILL at shutdown
  bool color = false;                     // colour the [NAME.I] prefixes
  FILE* out = stdout;
  FILE* err = stderr;
};

// One instance's command line as this host would run it.
struct CommandLine {
  const Instance* instance = nullptr;
  std::string path;  // resolved executable (the bare name when not found and !strict)
  std::vector<std::pair<std::string, std::string>> env;
  std::string text() const;  // "K=V ... PATH ARGS..." quoted for sh
};

// The instances of `host` with their command lines. strict: an executable that cannot be found
// throws fdp::InputError; otherwise its bare name is kept (dry runs).
std::vector<CommandLine> plan(const GraphFile& graph, const LaunchOptions& options, bool strict);

class Supervisor {
 public:
  Supervisor(const GraphFile& graph, LaunchOptions options);
  ~Supervisor();
  Supervisor(const Supervisor&) = delete;
  Supervisor& operator=(const Supervisor&) = delete;

  // Runs the graph until SIGINT/SIGTERM (then exit code 0 after the shutdown), the exit_with
  // process finishing (its status), a gate timing out (1), or nothing left to run or start
  // (0 if every instance exited with status 0, else 1). Call on the main thread before any
  // other thread exists: it blocks SIGINT/SIGTERM/SIGCHLD for the process (middleware threads
  // inherit the mask), and the children's PR_SET_PDEATHSIG follows the forking thread.
  int run();

 private:
  struct State;
  std::unique_ptr<State> s_;
};

}  // namespace fdp::launch
