// fdp_ctl: inspects and steers a running fdp graph over DDS.
//   fdp_ctl status [--json] | freeze I | unfreeze I | remove-component I
//   fdp_ctl add-component --checkpoint C.pb --component I [--await-parameters] [--host H]
//   fdp_ctl eval --tasks T1,T2 --episodes N [--seed S] [--top-k K] [--trained-on D1,C]
//                [--json out.json]
// Every command takes the transport flags of the graph (--dds, --domain, --topic-prefix, ...).
#include <CLI/CLI.hpp>

#include <cstdio>

#include "common/program.h"
#include "common/progress.h"
#include "common/runtime_env.h"
#include "common/strings.h"
#include "deploy/ctl/commands.h"
#include "deploy/ctl/eval_coordinator.h"
#include "deploy/ctl/graph_monitor.h"

int main(int argc, char** argv) {
  fdp::runtime::prepare_process(argv, {1});
  CLI::App app{"fdp_ctl: inspect and steer a running fdp graph"};
  app.require_subcommand(1);
  fdp::transport::TransportFlags dds;
  int64_t component = 0;
  int timeout_ms = 10000;
  auto* status = app.add_subcommand("status", "live components, routers and workers, with stats");
  int listen_ms = 1500;
  status->add_option("--listen-ms", listen_ms, "listen this long for statistics");
  bool status_json = false;
  status->add_flag("--json", status_json, "print the status as one JSON object (fdp.status)");
  auto* freeze = app.add_subcommand("freeze", "stop updates of component I (learner and actor)");
  auto* unfreeze = app.add_subcommand("unfreeze", "resume updates of component I");
  auto* remove = app.add_subcommand("remove-component", "drain and stop the actor of component I");
  for (auto* c : {freeze, unfreeze, remove})
    c->add_option("component", component, "component index")->required();
  fdp::ctl::AddComponent add;
  auto* add_cmd = app.add_subcommand("add-component", "start an actor for a component");
  add_cmd->add_option("--checkpoint", add.checkpoint, "checkpoint (.pb)")->required();
  add_cmd->add_option("--component", add.component, "component index")->required();
  add_cmd->add_flag("--await-parameters", add.await_parameters,
                    "a component the checkpoint lacks; served once the learner streams it");
  add_cmd->add_option("--source", add.source, "with --await-parameters: architecture source");
  add_cmd->add_option("--host", add.host, "another host: print the command to run there");
  add_cmd->add_option("--actor-bin", add.actor_binary, "fdp_actor to run");
  add_cmd->add_option("--log", add.log_file, "the actor's log file");
  fdp::ctl::EvalPlan plan;
  fdp::ctl::EvalSettings settings;
  std::string tasks, json;
  int worker_timeout_ms = 4000, wait_workers_ms = 30000;
  auto* eval = app.add_subcommand("eval", "evaluate over every live simulation worker");
  eval->add_option("--tasks", tasks, "task names, comma-separated")->required();
  eval->add_option("--episodes", plan.episodes, "episodes per task")->check(CLI::PositiveNumber);
  eval->add_option("--seed", plan.seed,
                   "seed of each task's first episode (default: held out from collections)");
  std::string trained_on;
  eval->add_option("--trained-on", trained_on,
                   "datasets (.hdf5) or checkpoints the graph's policy learned from, "
                   "comma-separated: the report says whether any evaluated seed is among them");
  eval->add_option("--top-k", plan.top_k, "components per request (0: all)");
  eval->add_option("--json", json, "write the results as JSON");
  eval->add_option("--video-dir", plan.video_dir,
                   "the workers film a sample of episodes: mp4s written here");
  eval->add_option("--videos", plan.videos,
                   "with --video-dir: episodes filmed per task (first ones)")
      ->check(CLI::NonNegativeNumber);
  std::string video_size = "320x240";
  eval->add_option("--video-size", video_size, "WxH of the films");
  eval->add_option("--worker-timeout-ms", worker_timeout_ms, "a worker unheard this long is lost");
  eval->add_option("--wait-workers-ms", wait_workers_ms, "give up after this long with no worker");
  for (auto* c : {status, freeze, unfreeze, remove, add_cmd, eval}) {
    fdp::transport::add_transport_flags(*c, dds);
    if (c != status && c != eval) c->add_option("--timeout-ms", timeout_ms, "confirmation wait");
  }
  return fdp::program::run(app, argc, argv, [&] {
    fdp::ctl::GraphMonitor monitor(dds.make_participant("ctl", "ctl"));
    const std::chrono::milliseconds timeout(timeout_ms);
    if (*status) {
      const auto st = fdp::ctl::status_snapshot(monitor, std::chrono::milliseconds(listen_ms));
      if (status_json)
        std::printf("%s\n", fdp::json::dump(st).c_str());
      else
        fdp::ctl::print_status(st, stdout);
      return 0;
    }
    if (*freeze) return fdp::ctl::set_frozen(monitor, component, true, timeout);
    if (*unfreeze) return fdp::ctl::set_frozen(monitor, component, false, timeout);
    if (*remove) return fdp::ctl::remove_component(monitor, component, timeout);
    if (*add_cmd) {
      add.transport = fdp::ctl::transport_args(dds);
      return fdp::ctl::add_component(monitor, add, timeout);
    }
    if (*eval) {
      plan.tasks = fdp::split_list(tasks);
      int w = 0, h = 0;
      fdp::parse_image_size(video_size, &w, &h);
      plan.video_width = uint32_t(w), plan.video_height = uint32_t(h);
      if (!trained_on.empty())
        plan.trained_on = fdp::data::TrainingSeeds::of_files(fdp::split_list(trained_on));
      settings.worker_timeout = std::chrono::milliseconds(worker_timeout_ms);
      settings.wait_for_workers = std::chrono::milliseconds(wait_workers_ms);
      fdp::Progress bar("eval", int64_t(plan.tasks.size()) * plan.episodes);
      settings.progress = [&bar](size_t done, size_t) { bar.update(int64_t(done), "episodes"); };
      auto outcome = fdp::ctl::run_evaluation(monitor, plan, settings);
      fdp::ctl::print_table(stdout, outcome, plan);
      if (!json.empty()) fdp::ctl::write_json(json, outcome, plan);
      return outcome.complete() ? 0 : 1;
    }
    return 0;
  });
}
