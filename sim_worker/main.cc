// fdp_sim: the MuJoCo task suite from the command line.
//   fdp_sim tasks
//   fdp_sim collect --task T --episodes N --out F.hdf5 [--seed S] [--strategy mixed|NAME] [--images
//   WxH] fdp_sim replay F.hdf5 --demo i fdp_sim eval --task T --episodes N --policy scripted
//   [--json out.json] [--video out.mp4]
//   fdp_sim eval --task T --episodes N --policy router [--dds V --domain D ...] [--top-k K]
//   fdp_sim worker [--dds V --domain D ...]   (episodes assigned by fdp_ctl eval)
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>

#include "common/error.h"
#include "common/log.h"
#include "common/process_info.h"
#include "common/program.h"
#include "common/progress.h"
#include "common/runtime_env.h"
#include "common/strings.h"
#include "data/dataset.h"
#include "sim_worker/chunking.h"
#include "sim_worker/collect.h"
#include "sim_worker/env.h"
#include "sim_worker/evaluate.h"
#include "sim_worker/layout.h"
#include "sim_worker/omp_env.h"
#include "sim_worker/renderer.h"
#include "sim_worker/scripted.h"
#include "sim_worker/suite.h"
#include "sim_worker/video.h"
#ifdef FDP_SIM_HAS_ROUTER
#include "common/signals.h"
#include "sim_worker/remote/episode_worker.h"
#include "sim_worker/remote/router_eval.h"
#include "transport/cli.h"
#endif

namespace {

using namespace fdp::sim;

int cmd_tasks(const std::string& dir, const std::string& sheet) {
  auto tasks = load_suite(dir);
  if (!sheet.empty()) {
    // The initial state of every task (seed 0) from its own camera, one tile each.
    const int w = 224, h = 168;
    std::vector<uint8_t> frames, frame;
    std::vector<std::string> labels;
    for (const auto& t : tasks) {
      Env env(t);
      env.reset(0);
      Renderer r(t->model(), w, h);
      r.render(env.data(), t->camera_id, frame);
      frames.insert(frames.end(), frame.begin(), frame.end());
      labels.push_back(std::to_string(t->task_id()) + " " + t->name());
    }
    write_labelled_sheet(sheet, frames, w, h, labels, 5);
  }
  std::printf("%d tasks in %s\n\n", static_cast<int>(tasks.size()), dir.c_str());
  std::printf("%-4s %-22s %-6s %-40s %s\n", "id", "name", "steps", "strategies", "description");
  for (const auto& t : tasks) {
    std::string strategies;
    for (const auto& s : t->strategy_names()) strategies += (strategies.empty() ? "" : ",") + s;
    std::printf("%-4d %-22s %-6d %-40s %s\n", t->task_id(), t->name().c_str(), t->max_steps(),
                strategies.c_str(), t->spec().description().c_str());
  }
  std::printf("\nobservation (%d doubles, same for every task, plus an integer task id):\n",
              kObsDim);
  for (const auto& f : kObsLayout)
    std::printf("  [%2d:%2d] %-10s %s\n", f.offset, f.offset + f.size, f.name, f.doc);
  std::printf(
      "\naction (%d doubles; the hand target moves at most %.3f m per step; %d x %.4f s "
      "per step):\n",
      kActionDim, kMaxMotionPerStep, kFrameSkip, kTimestep);
  for (int i = 0; i < kActionDim; ++i)
    std::printf("  [%d] %-9s [%6.2f, %5.2f] %s\n", i, kActionLayout[i].name, kActionLayout[i].lo,
                kActionLayout[i].hi, kActionLayout[i].doc);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  fdp::runtime::prepare_process(argv, {});
  fdp::sim::prefer_passive_openmp_wait(argv);
  CLI::App app{"fdp_sim: MuJoCo multitask suite, scripted demonstrations, datasets, evaluation"};
  app.require_subcommand(1);
  std::string tasks_dir = default_tasks_dir();
  std::string log_level;
  app.add_option("--tasks-dir", tasks_dir, "directory of task specs (*.pbtxt)");
  app.add_option("--log-level", log_level, "trace|debug|info|warn|error|off");

  auto* tasks_cmd =
      app.add_subcommand("tasks", "list the tasks with observation and action layouts");
  std::string tasks_sheet;
  tasks_cmd->add_option("--sheet", tasks_sheet, "also write a PNG of every task's initial scene");

  auto* collect_cmd = app.add_subcommand("collect", "record scripted demonstrations into HDF5");
  std::string task_name, out, strategy = "mixed", images, policy = "scripted", json_out, video,
                              sheet, video_size = "256x192";
  int episodes = 10, threads = 0, steps_after_success = 10, demo = 0;
  uint64_t seed = 0;
  bool keep_failures = false;
  double valid_fraction = 0.1;
  collect_cmd
      ->add_option("--task", task_name, "task name, spec path, or all (then --out is a directory)")
      ->required();
  collect_cmd->add_option("--episodes", episodes, "successful demos to record")->required();
  collect_cmd->add_option("--out", out, "output HDF5 file")->required();
  collect_cmd->add_option("--seed", seed,
                          "seed of the first episode (episode k: seed + k); keep below the "
                          "evaluation range (1000000)");
  collect_cmd->add_option("--strategy", strategy, "mixed (random per episode) or a strategy name");
  collect_cmd->add_option("--images", images, "also record agentview_image, WxH (e.g. 84x84)");
  std::string camera;
  collect_cmd->add_option("--camera", camera, "camera for --images (default: the task's)");
  collect_cmd->add_option("--threads", threads, "environments in parallel (OpenMP)");
  collect_cmd->add_option("--steps-after-success", steps_after_success, "steps kept after success");
  collect_cmd->add_option("--valid-fraction", valid_fraction, "share of demos in mask/valid");
  collect_cmd->add_flag("--keep-failures", keep_failures, "keep failed episodes too");

  auto* replay_cmd =
      app.add_subcommand("replay", "re-simulate a stored demo and check it reproduces");
  std::string replay_file;
  replay_cmd->add_option("file", replay_file, "HDF5 dataset")->required();
  replay_cmd->add_option("--demo", demo, "demo index (data/demo_<i>)");
  replay_cmd->add_option("--video", video, "write an mp4 of the replay");
  replay_cmd->add_option("--sheet", sheet, "write a contact-sheet PNG of the replay");
  replay_cmd->add_option("--video-size", video_size, "WxH of --video/--sheet");
  replay_cmd->add_option("--camera", camera, "camera for --video/--sheet (default: the task's)");

  auto* eval_cmd = app.add_subcommand("eval", "evaluate a policy: success rate, mean length");
  eval_cmd->add_option("--task", task_name, "task name, spec path, or 'all'")->required();
  eval_cmd->add_option("--episodes", episodes, "episodes per task");
  eval_cmd->add_option("--policy", policy,
                       "scripted, or router (actions from fdp_router over DDS)");
  eval_cmd->add_option("--strategy", strategy, "scripted strategy: mixed or a name");
  uint64_t eval_seed = fdp::data::kFirstEvalSeed;
  eval_cmd->add_option("--seed", eval_seed,
                       "seed of the first episode (default: held out from collections)");
  std::string trained_on;
  eval_cmd->add_option("--trained-on", trained_on,
                       "datasets (.hdf5) or checkpoints the policy learned from, comma-separated: "
                       "the report says whether any evaluated seed is among their demos'");
  int execute = 0, open_loop = 0;
  eval_cmd->add_option("--execute", execute,
                       "actions executed from each chunk before asking again (0: all)");
  eval_cmd->add_option("--open-loop", open_loop,
                       "scripted: plan this many steps from one observation (as a chunk)");
  eval_cmd->add_option("--threads", threads, "environments in parallel (OpenMP)");
  eval_cmd->add_option("--json", json_out, "write results as JSON");
  eval_cmd->add_option("--video", video, "write an mp4 of the first episode");
  eval_cmd->add_option("--sheet", sheet, "write a contact-sheet PNG of the first episode");
  eval_cmd->add_option("--video-size", video_size, "WxH of --video/--sheet");
  eval_cmd->add_option("--camera", camera,
                       "camera for --video/--sheet/--images (default: the task's)");
  int trace_every = 0;
  eval_cmd->add_option("--trace", trace_every, "print every k-th observation of the first episode");
#ifdef FDP_SIM_HAS_ROUTER
  fdp::transport::TransportFlags dds;
  fdp::transport::add_transport_flags(*eval_cmd, dds);
  fdp::sim::remote::RouterEvalFlags router_flags;
  fdp::sim::remote::add_router_eval_flags(*eval_cmd, router_flags);
  auto* worker_cmd = app.add_subcommand(
      "worker",
      "serve episodes for distributed evaluation (fdp_ctl eval) with actions from the router");
  fdp::transport::add_transport_flags(*worker_cmd, dds);
  fdp::sim::remote::add_router_eval_flags(*worker_cmd, router_flags);
  worker_cmd->add_option("--camera", camera, "camera for --images (default: the task's)");
#endif

  return fdp::program::run(app, argc, argv, [&]() -> int {
    if (!log_level.empty()) fdp::log::set_level(spdlog::level::from_str(log_level));
    if (*tasks_cmd) return cmd_tasks(tasks_dir, tasks_sheet);
#ifdef FDP_SIM_HAS_ROUTER
    if (*worker_cmd) {
      fdp::signals::block_termination_signals();  // before the middleware's threads exist
      fdp::sim::remote::EpisodeWorkerOptions wo;
      wo.policy = router_flags.resolved();
      wo.tasks_dir = tasks_dir;
      parse_image_size(router_flags.images, &wo.width, &wo.height);
      wo.camera = camera;
      fdp::sim::remote::EpisodeWorker worker(dds.make_participant("sim", "sim"), wo);
      std::printf("ready %s\n", worker.id().c_str());
      std::fflush(stdout);
      while (!fdp::signals::wait_for_termination(std::chrono::milliseconds(0)))
        worker.serve_for(std::chrono::milliseconds(100));
      return 0;
    }
#endif

    if (*collect_cmd) {
      // --task all: one file per task, <out>/<task>.hdf5 (out is a directory).
      std::vector<std::shared_ptr<const Task>> tasks;
      if (task_name == "all") {
        tasks = load_suite(tasks_dir);
        std::filesystem::create_directories(out);
      } else {
        tasks.push_back(load_task(task_name, tasks_dir));
      }
      for (const auto& task : tasks) {
        const std::string path = task_name == "all" ? out + "/" + task->name() + ".hdf5" : out;
        CollectOptions o;
        o.episodes = episodes;
        o.seed = seed;
        o.strategy = strategy;
        o.threads = threads;
        o.steps_after_success = steps_after_success;
        o.keep_failures = keep_failures;
        o.valid_fraction = valid_fraction;
        o.camera = camera;
        parse_image_size(images, &o.width, &o.height);
        fdp::Progress bar("collect " + task->name(), episodes);
        o.progress = [&bar](int d, int) { bar.update(d, "demos"); };
        auto s = collect(task, path, o);
        std::printf("%s: %d demos (%ld samples) in %.1f s, %d of %d episodes failed%s -> %s\n",
                    task->name().c_str(), s.demos, s.samples, s.seconds, s.failures, s.attempts,
                    keep_failures ? " (kept)" : " (dropped)", path.c_str());
        for (const auto& kv : s.per_strategy)
          std::printf("  strategy %-16s %d demos\n", kv.first.c_str(), kv.second);
      }
      return 0;
    }

    if (*replay_cmd) {
      fdp::data::DatasetReader r(replay_file);
      const std::string name = "demo_" + std::to_string(demo);
      fdp::data::Demo d = r.read(name, {});
      if (d.task.empty())
        fdp::fail("dataset {}, group data/{}: no 'task' attribute", replay_file, name);
      if (d.states.shape.size() != 2)
        fdp::fail("dataset {}, group data/{}: no 2-D states to replay from", replay_file, name);
      auto task = load_task(d.task, tasks_dir);
      Env env(task);
      std::vector<std::vector<double>> states;
      std::vector<Action> actions;
      const size_t S = d.states.row_size(), T = d.num_samples();
      if (d.actions.row_size() != kActionDim)
        fdp::fail("dataset {}, group data/{}: actions have {} columns, expected {}", replay_file,
                  name, d.actions.row_size(), kActionDim);
      for (size_t t = 0; t < T; ++t) {
        states.emplace_back(d.states.f.begin() + t * S, d.states.f.begin() + (t + 1) * S);
        Action a;
        std::copy_n(d.actions.f.begin() + t * kActionDim, kActionDim, a.begin());
        actions.push_back(a);
      }
      auto rep = replay_episode(env, states, actions);
      std::printf(
          "%s %s (task %s, strategy %s, seed %lld): %d steps, %s, max state error %.3g, "
          "success %s\n",
          replay_file.c_str(), name.c_str(), d.task.c_str(), d.strategy.c_str(),
          static_cast<long long>(d.seed), rep.steps,
          rep.bitwise_equal ? "reproduced bit for bit" : "DIFFERS", rep.max_state_error,
          rep.success ? "yes" : "no");
      if (!video.empty() || !sheet.empty()) {
        int w = 0, h = 0;
        parse_image_size(video_size, &w, &h);
        Renderer renderer(task->model(), w, h);
        std::vector<uint8_t> frames, frame;
        env.reset(0);
        env.set_state(states[0]);
        renderer.render(env.data(), task->camera(camera), frame);
        frames.insert(frames.end(), frame.begin(), frame.end());
        for (const auto& a : actions) {
          env.step(a);
          renderer.render(env.data(), task->camera(camera), frame);
          frames.insert(frames.end(), frame.begin(), frame.end());
        }
        if (!video.empty()) write_video(video, frames, w, h, 1.0 / (kTimestep * kFrameSkip) / 2);
        if (!sheet.empty()) write_contact_sheet(sheet, frames, w, h);
      }
      return rep.bitwise_equal ? 0 : 2;
    }

    if (*eval_cmd) {
      if (policy != "scripted" && policy != "router")
        fdp::fail(
            "--policy {}: fdp_sim evaluates 'scripted' policies and 'router' (the router "
            "service over DDS); in-process checkpoints are evaluated by fdp_learner eval",
            policy);
      std::vector<std::shared_ptr<const Task>> tasks;
      if (task_name == "all")
        tasks = load_suite(tasks_dir);
      else
        tasks.push_back(load_task(task_name, tasks_dir));
      EvalOptions eo_all;
      eo_all.episodes = episodes;
      eo_all.seed = eval_seed;
      eo_all.execute = execute;
      if (!trained_on.empty())
        eo_all.trained_on = fdp::data::TrainingSeeds::of_files(fdp::split_list(trained_on));
      eo_all.threads = threads;
      eo_all.show_progress = true;
      eo_all.policy_name = policy;
      eo_all.policy_detail = "strategy " + strategy;
      VideoRequest film{video, sheet, 0, 0, camera};
      parse_image_size(video_size, &film.width, &film.height);
      if (policy == "router") {
        if (trace_every > 0) fdp::fail("--policy router: --trace is for scripted policies");
#ifdef FDP_SIM_HAS_ROUTER
        namespace rm = fdp::sim::remote;
        eo_all.policy_detail.clear();
        parse_image_size(router_flags.images, &eo_all.width, &eo_all.height);
        eo_all.camera = camera;
        auto link = std::make_shared<rm::RouterLink>(dds.make_participant("sim", "sim"));
        auto run = rm::evaluate_with_router(link, tasks, eo_all, router_flags.resolved());
        print_report(stdout, run.report);
        rm::print_router_stats(stdout, run.stats);
        if (!json_out.empty()) write_report_json(json_out, run.report);
        if (film.wanted()) {
          const auto options = router_flags.resolved();
          record_episode(
              tasks.front(), [&] { return std::make_unique<rm::RouterPolicy>(link, options); },
              eo_all, film);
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
      const std::string st = strategy;
      if (open_loop > 0) eo_all.policy_detail += fmt::format(", open loop {}", open_loop);
      const PolicyFactory scripted = [st, open_loop]() -> std::unique_ptr<Policy> {
        if (open_loop > 0) return std::make_unique<OpenLoopScripted>(st, open_loop);
        return std::make_unique<ScriptedPolicy>(st);
      };
      auto report = evaluate(tasks, scripted, eo_all);
      print_report(stdout, report);
      if (!json_out.empty()) write_report_json(json_out, report);
      if (trace_every > 0) {
        Env env(tasks.front());
        ScriptedPolicy p(strategy);
        EpisodeOptions eo;
        eo.seed = eval_seed;
        EpisodeRecord rec;
        run_episode(env, p, eo, &rec);
        for (size_t t = 0; t < rec.obs.size(); t += trace_every) {
          const auto& o = rec.obs[t];
          const auto& a = rec.actions[t];
          std::printf(
              "t=%3zu hand %6.3f %6.3f %6.3f grip %.3f obj0 %6.3f %6.3f %6.3f goal %6.3f "
              "%6.3f %6.3f act %6.3f %6.3f %6.3f %5.2f r %.0f\n",
              t, o[0], o[1], o[2], o[3], o[4], o[5], o[6], o[18], o[19], o[20], a[0], a[1], a[2],
              a[3], rec.rewards[t]);
        }
      }
      if (film.wanted()) record_episode(tasks.front(), scripted, eo_all, film);
      return 0;
    }
    return 0;
  });
}
