// fdp_learner: trains and evaluates Factorized Diffusion Policies.
#include <torch/torch.h>
#include <CLI/CLI.hpp>

#include <cstdio>

#include "common/log.h"
#include "common/program.h"
#include "common/runtime_env.h"
#include "common/strings.h"
#include "learner/dataset_batches.h"
#include "learner/parameter_publisher.h"
#include "learner/plots.h"
#include "learner/sim_policy.h"
#include "learner/toy_job.h"
#include "learner/train_job.h"
#include "sim_worker/evaluate.h"
#include "sim_worker/omp_env.h"
#include "sim_worker/renderer.h"
#include "sim_worker/suite.h"
#include "transport/cli.h"

int main(int argc, char** argv) {
  CLI::App app{"fdp_learner: train and evaluate Factorized Diffusion Policies"};
  app.require_subcommand(1);
  int threads = 0;
  app.add_option("--threads", threads, "LibTorch/OpenMP threads (default: OMP_NUM_THREADS or 1)");

  fdp::learner::ToyJobOptions toy;
  auto* toy_cmd = app.add_subcommand(
      "toy", "train FDP and a same-budget DP on the synthetic multimodal task, sample, compare");
  toy_cmd->add_option("--components,-k", toy.components, "FDP components")
      ->check(CLI::Range(1, 64));
  toy_cmd->add_option("--width", toy.width, "residual-MLP width per component");
  toy_cmd->add_option("--steps", toy.steps, "training steps")->check(CLI::PositiveNumber);
  toy_cmd->add_option("--batch", toy.batch, "batch size")->check(CLI::PositiveNumber);
  toy_cmd->add_option("--samples", toy.samples, "samples per evaluated observation");
  toy_cmd->add_option("--out", toy.out, "write the FDP checkpoint here");
  toy_cmd->add_option("--eval-steps", toy.eval_steps, "denoising steps when sampling (0: config)");
  std::string sampler = "ddpm";
  toy_cmd->add_option("--sampler", sampler, "sampler for evaluation")
      ->check(CLI::IsMember({"ddpm", "ddim"}));
  bool no_baseline = false;
  toy_cmd->add_flag("--no-baseline", no_baseline, "skip the DP baseline");

  fdp::learner::TrainOptions train;
  std::string data;
  auto* train_cmd = app.add_subcommand("train", "train a policy on demonstration datasets");
  train_cmd->add_option("--data", data, "HDF5 datasets, comma-separated")->required();
  train_cmd->add_option("--config", train.config,
                        "PolicyConfig (text format); default FDP K=4 low-dim");
  train_cmd->add_option("--out", train.out, "checkpoint path")->required();
  train_cmd->add_option("--steps", train.steps, "total training steps")->check(CLI::PositiveNumber);
  train_cmd->add_option("--batch", train.batch, "batch size (default: the config's)");
  train_cmd->add_option("--val-every", train.val_every, "validation every N steps")
      ->check(CLI::PositiveNumber);
  train_cmd->add_option("--checkpoint-every", train.checkpoint_every, "checkpoint every N steps")
      ->check(CLI::PositiveNumber);
  train_cmd->add_option("--metrics", train.metrics, "append metrics as JSON lines here");
  train_cmd->add_flag("--resume", train.resume, "continue from --out if it exists");
  train_cmd->add_option("--seed", train.seed,
                        "training seed: batches, and (non-zero) initialisation and noise");

  fdp::learner::AdaptJobOptions adapt;
  std::string adapt_data;
  auto* adapt_cmd = app.add_subcommand("adapt", "adapt a trained policy to new demonstrations");
  adapt_cmd->add_option("--from", adapt.from, "base checkpoint")->required();
  adapt_cmd
      ->add_option("--mode", adapt.mode,
                   "router | router+encoder | new-component | new-component+encoder | full")
      ->required()
      ->check(CLI::IsMember(
          {"router", "router+encoder", "new-component", "new-component+encoder", "full"}));
  adapt_cmd->add_option("--data", adapt_data, "HDF5 datasets of the new task(s), comma-separated")
      ->required();
  adapt_cmd->add_option("--out", adapt.train.out, "adapted checkpoint")->required();
  adapt_cmd->add_option("--steps", adapt.train.steps, "adaptation steps")
      ->check(CLI::PositiveNumber);
  adapt_cmd->add_option("--batch", adapt.train.batch, "batch size (default: the base config's)");
  adapt_cmd->add_option("--source", adapt.source,
                        "new-component: component to take the architecture from");
  adapt_cmd->add_flag("--copy-source", adapt.copy_source,
                      "new-component: copy --source instead of the mean");
  adapt_cmd->add_option("--metrics", adapt.train.metrics, "append metrics as JSON lines here");
  std::string replay;
  adapt_cmd->add_option("--replay", replay,
                        "old tasks' datasets to mix in, PATH:N (first N demos), comma-separated");

  // Parameter streaming to a running graph (train and adapt).
  bool publish = false;
  int64_t publish_every = 50;
  std::string sign_key;
  fdp::transport::TransportFlags dds;
  for (auto* cmd : {train_cmd, adapt_cmd}) {
    cmd->add_flag("--publish", publish, "stream parameter versions to the graph over DDS");
    cmd->add_option("--publish-every", publish_every, "publish every N steps")
        ->check(CLI::PositiveNumber);
    cmd->add_option("--sign-key", sign_key,
                    "Ed25519 private key (PEM) that signs every published version");
    fdp::transport::add_transport_flags(*cmd, dds);
  }

  std::string ckpt;
  int64_t windows = 1024;
  auto* offline_cmd =
      app.add_subcommand("eval-offline", "action MSE against held-out demonstrations");
  offline_cmd->add_option("--checkpoint", ckpt, "checkpoint")->required();
  offline_cmd->add_option("--data", data, "HDF5 datasets, comma-separated")->required();
  offline_cmd->add_option("--windows", windows, "windows to evaluate");

  std::string task = "all", json;
  fdp::sim::EvalOptions eval;
  fdp::policy::ActOptions act;
  auto* eval_cmd =
      app.add_subcommand("eval", "closed-loop evaluation in the task suite, in process");
  eval_cmd->add_option("--checkpoint", ckpt, "checkpoint")->required();
  eval_cmd->add_option("--task", task, "task names or spec paths (comma-separated), or 'all'");
  eval_cmd->add_option("--episodes", eval.episodes, "episodes per task")
      ->check(CLI::PositiveNumber);
  eval_cmd->add_option("--seed", eval.seed,
                       "first episode seed (default: held out from collections)");
  eval_cmd->add_option("--top-k", act.top_k, "evaluate only each request's k largest weights");
  std::string eval_sampler;
  eval_cmd->add_option("--sampler", eval_sampler, "ddim | ddpm (default: the config's)")
      ->check(CLI::IsMember({"ddim", "ddpm"}));
  eval_cmd->add_option("--denoising-steps", act.steps, "inference steps (0: the config's)");
  eval_cmd->add_option("--execute", eval.execute,
                       "actions executed from each chunk before re-planning (0: n_action_steps)");
  bool trace = false;
  eval_cmd->add_flag("--trace", trace,
                     "print each act() of the first episode: observation and actions returned");
  std::string trained_on;
  eval_cmd->add_option("--trained-on", trained_on,
                       "more datasets or checkpoints to check the seeds against (the "
                       "checkpoint's own training data is always checked)");
  eval_cmd->add_option("--json", json, "write the report as JSON here");
  fdp::sim::VideoRequest film;
  std::string film_size = "320x240";
  eval_cmd->add_option("--video", film.video, "film the first episode again as an mp4");
  eval_cmd->add_option("--sheet", film.sheet, "and/or as a contact-sheet PNG");
  eval_cmd->add_option("--video-size", film_size, "WxH of --video/--sheet");
  eval_cmd->add_option("--video-camera", film.camera,
                       "camera of --video/--sheet (default: the task's)");

  // Plots (PNG).
  std::string png, metrics_log, reports, labels;
  auto* loss_plot = app.add_subcommand("plot-loss", "training loss and validation MSE as PNG");
  loss_plot->add_option("--metrics", metrics_log, "--metrics log of train/adapt")->required();
  auto* success_plot =
      app.add_subcommand("plot-success", "per-task success rates of evaluation reports as PNG");
  success_plot->add_option("--json", reports, "eval --json reports, comma-separated")->required();
  success_plot->add_option("--labels", labels, "one label per report, comma-separated");
  auto* weights_plot = app.add_subcommand(
      "plot-weights", "router weight of each component over one episode (in process) as PNG");
  weights_plot->add_option("--checkpoint", ckpt, "checkpoint")->required();
  weights_plot->add_option("--task", task, "task name or spec path")->required();
  weights_plot->add_option("--seed", eval.seed, "episode seed");
  auto* router_plot = app.add_subcommand(
      "plot-router", "task x component heatmap of mean router weights in eval reports as PNG");
  router_plot->add_option("--json", reports, "fdp_learner eval --json reports, comma-separated")
      ->required();
  for (auto* cmd : {loss_plot, success_plot, weights_plot, router_plot})
    cmd->add_option("--out", png, "PNG to write")->required();

  return fdp::program::run(app, argc, argv, [&] {
    if (*eval_cmd) fdp::sim::prefer_passive_openmp_wait(argv);
    fdp::runtime::prepare_process(argv, {threads});
    torch::set_num_threads(fdp::runtime::thread_count());
    auto log = fdp::log::get("learner");
    std::unique_ptr<fdp::learner::ParameterPublisher> publisher;
    if (publish && (*train_cmd || *adapt_cmd)) {
      std::optional<fdp::transport::ModuleSigner> signer;
      if (!sign_key.empty()) signer = fdp::transport::ModuleSigner::load(sign_key);
      publisher = std::make_unique<fdp::learner::ParameterPublisher>(
          dds.make_participant("learner", "learner"), std::move(signer));
      auto hook = fdp::learner::publishing_hook(*publisher, publish_every,
                                                *train_cmd ? train.steps : adapt.train.steps);
      train.after_step = hook;
      adapt.train.after_step = hook;
      adapt.widen_action_clip = false;  // the running router keeps its clip
    }
    if (*toy_cmd) {
      toy.baseline = !no_baseline;
      toy.ddpm = sampler == "ddpm";
      std::fputs(fdp::learner::format_report(fdp::learner::run_toy_job(toy)).c_str(), stdout);
    } else if (*train_cmd) {
      train.data = fdp::learner::split_files(data);
      auto s = fdp::learner::run_training(train);
      std::printf(
          "trained steps %ld..%ld in %.1f s, loss %.4f, validation MSE %.4f -> %.4f, checkpoint "
          "%s\n",
          long(s.first_step), long(s.steps), s.seconds, s.final_loss, s.first_val_mse,
          s.last_val_mse, train.out.c_str());
    } else if (*adapt_cmd) {
      adapt.train.data = fdp::learner::split_files(adapt_data);
      if (!replay.empty()) {
        for (const auto& r : fdp::learner::split_files(replay)) adapt.train.data.push_back(r);
      }
      auto s = fdp::learner::run_adaptation(adapt);
      std::printf(
          "adapt %s: K=%ld, %ld of %ld parameters trainable (%.2f%%); steps %ld..%ld, "
          "validation MSE %.4f -> %.4f, checkpoint %s\n",
          adapt.mode.c_str(), long(s.components), long(s.trainable), long(s.total),
          100.0 * s.trainable / s.total, long(s.train.first_step), long(s.train.steps),
          s.train.first_val_mse, s.train.last_val_mse, adapt.train.out.c_str());
    } else if (*offline_cmd) {
      auto r = fdp::learner::evaluate_offline(ckpt, fdp::learner::split_files(data), windows, 0);
      std::printf("%zu windows: action MSE %.5f over the chunk, %.5f over the executed steps\n",
                  r.windows, r.mse_chunk, r.mse_executed);
    } else if (*eval_cmd) {
      std::vector<std::shared_ptr<const fdp::sim::Task>> tasks;
      if (task == "all") {
        tasks = fdp::sim::load_suite();
      } else {
        for (const auto& t : fdp::split_list(task)) tasks.push_back(fdp::sim::load_task(t));
      }
      act.ddpm = eval_sampler == "ddpm";
      fdp::parse_image_size(film_size, &film.width, &film.height);
      auto report = fdp::learner::evaluate_checkpoint(ckpt, tasks, eval, act, trace,
                                                      fdp::split_list(trained_on), film);
      fdp::sim::print_report(stdout, report);
      if (!json.empty()) fdp::sim::write_report_json(json, report);
    } else if (*loss_plot) {
      fdp::learner::plot::write_line_chart(png, fdp::learner::plot::loss_chart(metrics_log));
    } else if (*success_plot) {
      fdp::learner::plot::write_bar_chart(
          png,
          fdp::learner::plot::success_chart(fdp::split_list(reports), fdp::split_list(labels)));
    } else if (*weights_plot) {
      fdp::learner::write_router_weights_plot(ckpt, fdp::sim::load_task(task), eval.seed, png);
    } else if (*router_plot) {
      fdp::learner::plot::write_heatmap(
          png, fdp::learner::plot::router_heatmap(fdp::split_list(reports)));
    }
    if (!png.empty()) std::printf("wrote %s\n", png.c_str());
    return 0;
  });
}
