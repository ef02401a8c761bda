// fdp_launch: starts the processes of one host of an fdp graph file, supervises and stops them.
//   fdp_launch GRAPH.pbtxt [--host H] [--set name=value]... [--dry-run] [--bin-dir D]
//              [--grace-s S]
// See deploy/launcher/README.md.
#include <unistd.h>

#include <CLI/CLI.hpp>

#include <cstdio>

#include "common/process_info.h"
#include "common/program.h"
#include "common/runtime_env.h"
#include "deploy/launcher/graph_file.h"
#include "deploy/launcher/supervisor.h"

int main(int argc, char** argv) {
  CLI::App app{"fdp_launch: run the processes of this host of an fdp graph file"};
  std::string graph_path;
  std::vector<std::string> sets;
  bool dry_run = false;
  double grace_s = 5;
  fdp::launch::LaunchOptions options;
  options.host = fdp::process::hostname();
  app.add_option("graph", graph_path, "graph file (protobuf text, proto/fdp/graph.proto)")
      ->required();
  app.add_option("--host", options.host, "start the processes of this host (default: hostname)");
  app.add_option("--set", sets, "override a graph parameter: name=value (repeatable)");
  app.add_flag("--dry-run", dry_run, "print this host's command lines instead of running them");
  app.add_option("--bin-dir", options.binaries.bin_dir, "look for fdp binaries here first");
  app.add_option("--grace-s", grace_s, "seconds between SIGTERM and SIGKILL at shutdown")
      ->check(CLI::NonNegativeNumber);
  return fdp::program::run(app, argc, argv, [&] {
    // Inherited by every process started: none then re-executes itself to set them.
    fdp::runtime::set_blas_environment();
    options.grace = std::chrono::milliseconds(static_cast<int64_t>(grace_s * 1000));
    options.color = isatty(STDOUT_FILENO);

    fdp::launch::Overrides overrides;
    for (const auto& s : sets) {
      auto [name, value] = fdp::launch::parse_assignment(s);
      overrides[name] = value;
    }
    const auto graph = fdp::launch::GraphFile::load(graph_path, overrides);
    if (dry_run) {
      for (const auto& c : fdp::launch::plan(graph, options, /*strict=*/false))
        std::printf("%s: %s\n", c.instance->label.c_str(), c.text().c_str());
      for (const auto& p : graph.processes()) {
        for (const auto& in : p.instances) {
          if (!fdp::launch::GraphFile::runs_on(in, options.host))
            std::printf("# %s runs on host %s\n", in.label.c_str(), in.host.c_str());
        }
      }
      return 0;
    }
    fdp::launch::Supervisor supervisor(graph, options);
    return supervisor.run();
  });
}
