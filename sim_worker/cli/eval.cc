#include "sim_worker/cli/commands.h"

#include <fmt/format.h>

#include <cstdio>
#include <memory>
#include <vector>

#include "common/error.h"
#include "common/log.h"
#include "common/process_info.h"
#include "common/strings.h"
#include "sim_worker/chunking.h"
#include "sim_worker/env.h"
#include "sim_worker/runner.h"
#include "sim_worker/scripted.h"
#include "sim_worker/suite.h"

namespace fdp::sim::cli {

int eval(EvalArgs& a, const std::string& tasks_dir) {
  if (a.policy != "scripted" && a.policy != "router")
    fdp::fail(
        "--policy {}: fdp_sim evaluates 'scripted' policies and 'router' (the router "
        "service over DDS); in-process checkpoints are evaluated by fdp_learner eval",
        a.policy);
  std::vector<std::shared_ptr<const Task>> tasks;
  if (a.task == "all")
    tasks = load_suite(tasks_dir);
  else
    tasks.push_back(load_task(a.task, tasks_dir));
  EvalOptions eo_all;
  eo_all.episodes = a.episodes;
  eo_all.seed = a.seed;
  eo_all.execute = a.execute;
  eo_all.control_hz = a.control_hz;
  if (!a.trained_on.empty())
    eo_all.trained_on = fdp::data::TrainingSeeds::of_files(fdp::split_list(a.trained_on));
  eo_all.threads = a.threads;
  eo_all.show_progress = true;
  eo_all.policy_name = a.policy;
  eo_all.policy_detail = "strategy " + a.strategy;
  const VideoRequest film = a.film.request();
  if (a.policy == "router") {
    if (a.trace_every > 0) fdp::fail("--policy router: --trace is for scripted policies");
#ifdef FDP_SIM_HAS_ROUTER
    namespace rm = fdp::sim::remote;
    eo_all.policy_detail.clear();
    parse_image_size(a.router.images, &eo_all.width, &eo_all.height);
    eo_all.camera = a.film.camera;
    auto link = std::make_shared<rm::RouterLink>(a.dds.make_participant("sim", "sim"));
    auto run = rm::evaluate_with_router(link, tasks, eo_all, a.router.resolved());
    print_report(stdout, run.report);
    rm::print_router_stats(stdout, run.stats);
    if (!a.json.empty()) write_report_json(a.json, run.report);
    if (film.wanted()) {
      const auto options = a.router.resolved();
      record_episode(
          tasks.front(), [&] { return std::make_unique<rm::RouterPolicy>(link, options); }, eo_all,
          film);
    }
    const long hwm = static_cast<long>(fdp::process::peak_rss_bytes() / 1024);
    fdp::log::get("sim")->info(
        "{} EpisodeResults published; peak resident memory VmHWM {} KiB "
        "({:.1f} MiB)",
        run.published, hwm, hwm / 1024.0);
    return 0;
#else
    fdp::fail("--policy router: this fdp_sim was built without fdp::transport");
#endif
  }
  const std::string st = a.strategy;
  if (a.open_loop > 0) eo_all.policy_detail += fmt::format(", open loop {}", a.open_loop);
  const PolicyFactory scripted = [st, open_loop = a.open_loop]() -> std::unique_ptr<Policy> {
    if (open_loop > 0) return std::make_unique<OpenLoopScripted>(st, open_loop);
    return std::make_unique<ScriptedPolicy>(st);
  };
  auto report = evaluate(tasks, scripted, eo_all);
  print_report(stdout, report);
  if (!a.json.empty()) write_report_json(a.json, report);
  if (a.trace_every > 0) {
    Env env(tasks.front());
    ScriptedPolicy p(a.strategy);
    EpisodeOptions eo;
    eo.seed = a.seed;
    EpisodeRecord rec;
    run_episode(env, p, eo, &rec);
    for (size_t t = 0; t < rec.obs.size(); t += a.trace_every) {
      const auto& o = rec.obs[t];
      const auto& a = rec.actions[t];
      std::printf(
          "t=%3zu hand %6.3f %6.3f %6.3f grip %.3f obj0 %6.3f %6.3f %6.3f goal %6.3f "
          "%6.3f %6.3f act %6.3f %6.3f %6.3f %5.2f r %.0f\n",
          t, o[0], o[1], o[2], o[3], o[4], o[5], o[6], o[18], o[19], o[20], a[0], a[1], a[2], a[3],
          rec.rewards[t]);
    }
  }
  if (film.wanted()) record_episode(tasks.front(), scripted, eo_all, film);
  return 0;
}

}  // namespace fdp::sim::cli
