// fdp_router: serves action requests with a Factorized Diffusion Policy whose components run in
// fdp_actor processes.
//   fdp_router --checkpoint C.pb [--dds fastdds|cyclonedds] [--domain D]
#include <torch/torch.h>
#include <CLI/CLI.hpp>

#include <atomic>
#include <cstdio>
#include <thread>

#include "common/log.h"
#include "common/program.h"
#include "common/runtime_env.h"
#include "common/signals.h"
#include "router_service/router_service.h"
#include "transport/cli.h"

int main(int argc, char** argv) {
  CLI::App app{"fdp_router: the router service of a Factorized Diffusion Policy graph"};
  fdp::router::RouterOptions options;
  int threads = 1, step_deadline_ms = 250, request_deadline_ms = 10000, stats_ms = 1000;
  app.add_option("--checkpoint", options.checkpoint, "policy checkpoint (.pb)")->required();
  app.add_option("--max-batch", options.max_batch, "requests in the batch in flight")
      ->check(CLI::PositiveNumber);
  bool no_join = false;
  app.add_flag("--no-join", no_join,
               "requests wait for the batch in flight to finish instead of joining it at its "
               "next denoising step");
  int batch_window_us = 5000;
  app.add_option("--batch-window-us", batch_window_us,
                 "with --no-join, under concurrent load, wait up to this long (and a fifth of the "
                 "last batch's time) to fill a batch (0: never wait)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--step-deadline-ms", step_deadline_ms,
                 "per-step deadline for actors; a late actor is left out of that request")
      ->check(CLI::PositiveNumber);
  app.add_option("--request-deadline-ms", request_deadline_ms,
                 "time budget of a request that sets none")
      ->check(CLI::PositiveNumber);
  app.add_option("--max-queue", options.max_queue,
                 "requests waiting beyond this many are refused (unavailable) at once")
      ->check(CLI::PositiveNumber);
  app.add_option("--steps", options.steps, "denoising steps (0: the checkpoint's config)");
  app.add_flag("--ddpm", options.ddpm, "sample with DDPM instead of the config's sampler");
  app.add_option("--learner-key", options.learner_key,
                 "Ed25519 public key (PEM) of the learner: take only streamed versions it signed");
  app.add_option("--threads", threads, "LibTorch threads")->check(CLI::PositiveNumber);
  app.add_option("--stats-period-ms", stats_ms, "statistics period")->check(CLI::PositiveNumber);
  fdp::transport::TransportFlags dds;
  fdp::transport::add_transport_flags(app, dds);
  return fdp::program::run(app, argc, argv, [&] {
    options.step_deadline = std::chrono::milliseconds(step_deadline_ms);
    options.batch_window = std::chrono::microseconds(batch_window_us);
    options.join_in_flight = !no_join;
    options.request_deadline = std::chrono::milliseconds(request_deadline_ms);
    options.stats_period = std::chrono::milliseconds(stats_ms);

    fdp::runtime::prepare_process(argv, {threads});
    torch::set_num_threads(fdp::runtime::thread_count());
    fdp::signals::block_termination_signals();
    auto log = fdp::log::get("router");
    auto participant = dds.make_participant("router", "router");
    fdp::router::RouterService service(options, participant);
    std::atomic<bool> done{false};
    std::thread signals([&] {
      while (!done) {
        if (auto sig = fdp::signals::wait_for_termination(std::chrono::milliseconds(200))) {
          log->info("{}: signal {}, stopping", service.id(), *sig);
          service.stop();
          return;
        }
      }
    });
    // Joined however run() ends: a joinable thread destroyed by an exception would abort.
    struct Joiner {
      std::atomic<bool>& done;
      std::thread& thread;
      ~Joiner() {
        done = true;
        thread.join();
      }
    } joiner{done, signals};
    std::printf("ready %s\n", service.id().c_str());
    std::fflush(stdout);
    service.run();
    return 0;
  });
}
