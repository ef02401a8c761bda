// fdp_actor: serves one diffusion component of a checkpoint over DDS.
//   fdp_actor --checkpoint C.pb --component I [--dds fastdds|cyclonedds] [--domain D]
//   fdp_actor --checkpoint C.pb --component K --await-parameters [--source S]  (a new one)
#include <torch/torch.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>

#include "actor/actor.h"
#include "common/log.h"
#include "common/program.h"
#include "common/runtime_env.h"
#include "common/signals.h"
#include "transport/cli.h"

int main(int argc, char** argv) {
  CLI::App app{"fdp_actor: serve one component of a Factorized Diffusion Policy over DDS"};
  fdp::actor::ActorOptions options;
  int threads = 1;
  int stats_ms = 1000;
  app.add_option("--checkpoint", options.checkpoint, "policy checkpoint (.pb)")->required();
  app.add_option("--component", options.component, "component index to serve")
      ->required()
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--await-parameters", options.await_parameters,
               "serve a component the checkpoint does not hold yet (index >= K) once the "
               "learner streams its first version (new-component adaptation)");
  app.add_option("--source", options.source,
                 "with --await-parameters: the component whose architecture it has")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--learner-key", options.learner_key,
                 "Ed25519 public key (PEM) of the learner: take only streamed versions it signed");
  app.add_option("--threads", threads, "LibTorch threads")->check(CLI::PositiveNumber);
  app.add_option("--stats-period-ms", stats_ms, "statistics period")->check(CLI::PositiveNumber);
  fdp::transport::TransportFlags dds;
  fdp::transport::add_transport_flags(app, dds);
  return fdp::program::run(app, argc, argv, [&] {
    fdp::runtime::prepare_process(argv, {threads});
    torch::set_num_threads(fdp::runtime::thread_count());
    fdp::signals::block_termination_signals();
    auto log = fdp::log::get("actor");
    auto participant = dds.make_participant("actor", "actor-" + std::to_string(options.component));
    fdp::actor::Actor actor(options, participant);
    std::printf("ready %s\n", actor.id().c_str());
    std::fflush(stdout);
    auto next_stats = std::chrono::steady_clock::now();
    while (!actor.shutdown_requested()) {
      if (auto sig = fdp::signals::wait_for_termination(std::chrono::milliseconds(100))) {
        log->info("{}: signal {}, draining", actor.id(), *sig);
        break;
      }
      const auto now = std::chrono::steady_clock::now();
      if (now >= next_stats) {
        actor.publish_statistics();
        actor.reannounce();
        // After a pause, one publication rather than one per period missed.
        next_stats = std::max(next_stats + std::chrono::milliseconds(stats_ms), now);
      }
    }
    actor.drain();
    return 0;
  });
}
