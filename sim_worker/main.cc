// fdp_sim: the MuJoCo task suite from the command line. Each subcommand is in sim_worker/cli/.
//   fdp_sim tasks [--sheet PNG]
//   fdp_sim collect --task T --episodes N --out F.hdf5 [--seed S] [--strategy mixed|NAME]
//                   [--images WxH]
//   fdp_sim replay F.hdf5 --demo i
//   fdp_sim eval --task T --episodes N --policy scripted [--json out.json] [--video out.mp4]
//   fdp_sim eval --task T --episodes N --policy router [--dds V --domain D ...] [--top-k K]
//   fdp_sim worker [--dds V --domain D ...]   (episodes assigned by fdp_ctl eval)
#include <CLI/CLI.hpp>
#include <string>

#include "common/log.h"
#include "common/program.h"
#include "common/runtime_env.h"
#include "sim_worker/cli/commands.h"
#include "sim_worker/omp_env.h"
#include "sim_worker/suite.h"

namespace {

void add_film_flags(CLI::App& cmd, fdp::sim::cli::FilmArgs& f, const char* what) {
  cmd.add_option("--video", f.video, std::string("write an mp4 of ") + what);
  cmd.add_option("--sheet", f.sheet, std::string("write a contact-sheet PNG of ") + what);
  cmd.add_option("--video-size", f.size, "WxH of --video/--sheet");
}

}  // namespace

int main(int argc, char** argv) {
  namespace cli = fdp::sim::cli;
  fdp::runtime::prepare_process(argv, {});
  fdp::sim::prefer_passive_openmp_wait(argv);
  CLI::App app{"fdp_sim: MuJoCo multitask suite, scripted demonstrations, datasets, evaluation"};
  app.require_subcommand(1);
  std::string tasks_dir = fdp::sim::default_tasks_dir();
  std::string log_level;
  app.add_option("--tasks-dir", tasks_dir, "directory of task specs (*.pbtxt)");
  app.add_option("--log-level", log_level, "trace|debug|info|warn|error|off");

  auto* tasks_cmd =
      app.add_subcommand("tasks", "list the tasks with observation and action layouts");
  std::string tasks_sheet;
  tasks_cmd->add_option("--sheet", tasks_sheet, "also write a PNG of every task's initial scene");

  auto* collect_cmd = app.add_subcommand("collect", "record scripted demonstrations into HDF5");
  cli::CollectArgs collect;
  collect_cmd
      ->add_option("--task", collect.task,
                   "task name, spec path, or all (then --out is a directory)")
      ->required();
  collect_cmd->add_option("--episodes", collect.episodes, "successful demos to record")->required();
  collect_cmd->add_option("--out", collect.out, "output HDF5 file")->required();
  collect_cmd->add_option("--seed", collect.seed,
                          "seed of the first episode (episode k: seed + k); keep below the "
                          "evaluation range (1000000)");
  collect_cmd->add_option("--strategy", collect.strategy,
                          "mixed (random per episode) or a strategy name");
  collect_cmd->add_option("--images", collect.images,
                          "also record agentview_image, WxH (e.g. 84x84)");
  collect_cmd->add_option("--camera", collect.camera, "camera for --images (default: the task's)");
  collect_cmd->add_option("--threads", collect.threads, "environments in parallel (OpenMP)");
  collect_cmd->add_option("--steps-after-success", collect.steps_after_success,
                          "steps kept after success");
  collect_cmd->add_option("--valid-fraction", collect.valid_fraction,
                          "share of demos in mask/valid");
  collect_cmd->add_flag("--keep-failures", collect.keep_failures, "keep failed episodes too");

  auto* replay_cmd =
      app.add_subcommand("replay", "re-simulate a stored demo and check it reproduces");
  cli::ReplayArgs replay;
  replay_cmd->add_option("file", replay.file, "HDF5 dataset")->required();
  replay_cmd->add_option("--demo", replay.demo, "demo index (data/demo_<i>)");
  add_film_flags(*replay_cmd, replay.film, "the replay");
  replay_cmd->add_option("--camera", replay.film.camera,
                         "camera for --video/--sheet (default: the task's)");

  auto* eval_cmd = app.add_subcommand("eval", "evaluate a policy: success rate, mean length");
  cli::EvalArgs eval;
  eval_cmd->add_option("--task", eval.task, "task name, spec path, or 'all'")->required();
  eval_cmd->add_option("--episodes", eval.episodes, "episodes per task");
  eval_cmd->add_option("--policy", eval.policy,
                       "scripted, or router (actions from fdp_router over DDS)");
  eval_cmd->add_option("--strategy", eval.strategy, "scripted strategy: mixed or a name");
  eval_cmd->add_option("--seed", eval.seed,
                       "seed of the first episode (default: held out from collections)");
  eval_cmd->add_option("--trained-on", eval.trained_on,
                       "datasets (.hdf5) or checkpoints the policy learned from, comma-separated: "
                       "the report says whether any evaluated seed is among their demos'");
  eval_cmd->add_option("--execute", eval.execute,
                       "actions executed from each chunk before asking again (0: all)");
  eval_cmd->add_option("--open-loop", eval.open_loop,
                       "scripted: plan this many steps from one observation (as a chunk)");
  eval_cmd
      ->add_option("--control-hz", eval.control_hz,
                   "pace each step to 1/HZ s, as a robot's controller runs (0: flat out)")
      ->check(CLI::NonNegativeNumber);
  eval_cmd->add_option("--threads", eval.threads, "environments in parallel (OpenMP)");
  eval_cmd->add_option("--json", eval.json, "write results as JSON");
  add_film_flags(*eval_cmd, eval.film, "the first episode");
  eval_cmd->add_option("--camera", eval.film.camera,
                       "camera for --video/--sheet/--images (default: the task's)");
  eval_cmd->add_option("--trace", eval.trace_every,
                       "print every k-th observation of the first episode");
#ifdef FDP_SIM_HAS_ROUTER
  fdp::transport::add_transport_flags(*eval_cmd, eval.dds);
  fdp::sim::remote::add_router_eval_flags(*eval_cmd, eval.router);
  auto* worker_cmd = app.add_subcommand(
      "worker",
      "serve episodes for distributed evaluation (fdp_ctl eval) with actions from the router");
  cli::WorkerArgs worker;
  fdp::transport::add_transport_flags(*worker_cmd, worker.dds);
  fdp::sim::remote::add_router_eval_flags(*worker_cmd, worker.router);
  worker_cmd->add_option("--camera", worker.camera, "camera for --images (default: the task's)");
#endif

  return fdp::program::run(app, argc, argv, [&]() -> int {
    if (!log_level.empty()) fdp::log::set_level(spdlog::level::from_str(log_level));
    if (*tasks_cmd) return cli::tasks(tasks_dir, tasks_sheet);
    if (*collect_cmd) return cli::collect(collect, tasks_dir);
    if (*replay_cmd) return cli::replay(replay, tasks_dir);
    if (*eval_cmd) return cli::eval(eval, tasks_dir);
#ifdef FDP_SIM_HAS_ROUTER
    if (*worker_cmd) return cli::worker(worker, tasks_dir);
#endif
    return 0;
  });
}
