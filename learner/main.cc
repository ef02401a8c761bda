// fdp_learner: trains and evaluates Factorized Diffusion Policies. Parses the command line and
// calls one subcommand of learner/cli/.
#include <torch/torch.h>
#include <CLI/CLI.hpp>

#include "common/program.h"
#include "common/runtime_env.h"
#include "learner/cli/commands.h"
#include "sim_worker/omp_env.h"

namespace {
namespace cli = fdp::learner::cli;

void add_publish_flags(CLI::App& cmd, cli::PublishArgs& p) {
  cmd.add_flag("--publish", p.publish, "stream parameter versions to the graph over DDS");
  cmd.add_option("--publish-every", p.every, "publish every N steps")->check(CLI::PositiveNumber);
  cmd.add_option("--sign-key", p.sign_key,
                 "Ed25519 private key (PEM) that signs every published version");
  fdp::transport::add_transport_flags(cmd, p.dds);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"fdp_learner: train and evaluate Factorized Diffusion Policies"};
  app.require_subcommand(1);
  int threads = 0;
  app.add_option("--threads", threads, "LibTorch/OpenMP threads (default: OMP_NUM_THREADS or 1)");

  cli::ToyArgs toy;
  auto* toy_cmd = app.add_subcommand(
      "toy", "train FDP and a same-budget DP on the synthetic multimodal task, sample, compare");
  toy_cmd->add_option("--components,-k", toy.job.components, "FDP components")
      ->check(CLI::Range(1, 64));
  toy_cmd->add_option("--width", toy.job.width, "residual-MLP width per component");
  toy_cmd->add_option("--steps", toy.job.steps, "training steps")->check(CLI::PositiveNumber);
  toy_cmd->add_option("--batch", toy.job.batch, "batch size")->check(CLI::PositiveNumber);
  toy_cmd->add_option("--samples", toy.job.samples, "samples per evaluated observation");
  toy_cmd->add_option("--out", toy.job.out, "write the FDP checkpoint here");
  toy_cmd->add_option("--eval-steps", toy.job.eval_steps,
                      "denoising steps when sampling (0: config)");
  toy_cmd->add_option("--sampler", toy.sampler, "sampler for evaluation")
      ->check(CLI::IsMember({"ddpm", "ddim"}));
  toy_cmd->add_flag("--no-baseline", toy.no_baseline, "skip the DP baseline");

  cli::TrainArgs train;
  auto& to = train.options;
  auto* train_cmd = app.add_subcommand("train", "train a policy on demonstration datasets");
  train_cmd->add_option("--data", train.data, "HDF5 datasets, comma-separated")->required();
  train_cmd->add_option("--config", to.config,
                        "PolicyConfig (text format); default FDP K=4 low-dim");
  train_cmd->add_option("--out", to.out, "checkpoint path")->required();
  train_cmd->add_option("--steps", to.steps, "total training steps")->check(CLI::PositiveNumber);
  train_cmd->add_option("--batch", to.batch, "batch size (default: the config's)");
  train_cmd->add_option("--val-every", to.val_every, "validation every N steps")
      ->check(CLI::PositiveNumber);
  train_cmd->add_option("--checkpoint-every", to.checkpoint_every, "checkpoint every N steps")
      ->check(CLI::PositiveNumber);
  train_cmd->add_option("--metrics", to.metrics, "append metrics as JSON lines here");
  train_cmd->add_flag("--resume", to.resume, "continue from --out if it exists");
  train_cmd->add_option("--seed", to.seed,
                        "training seed: batches, and (non-zero) initialisation and noise");
  add_publish_flags(*train_cmd, train.publish);

  cli::AdaptArgs adapt;
  auto& ao = adapt.options;
  auto* adapt_cmd = app.add_subcommand("adapt", "adapt a trained policy to new demonstrations");
  adapt_cmd->add_option("--from", ao.from, "base checkpoint")->required();
  adapt_cmd
      ->add_option("--mode", ao.mode,
                   "router | router+encoder | new-component | new-component+encoder | full")
      ->required()
      ->check(CLI::IsMember(
          {"router", "router+encoder", "new-component", "new-component+encoder", "full"}));
  adapt_cmd->add_option("--data", adapt.data, "HDF5 datasets of the new task(s), comma-separated")
      ->required();
  adapt_cmd->add_option("--out", ao.train.out, "adapted checkpoint")->required();
  adapt_cmd->add_option("--steps", ao.train.steps, "adaptation steps")->check(CLI::PositiveNumber);
  adapt_cmd->add_option("--batch", ao.train.batch, "batch size (default: the base config's)");
  adapt_cmd->add_option("--source", ao.source,
                        "new-component: component to take the architecture from");
  adapt_cmd->add_flag("--copy-source", ao.copy_source,
                      "new-component: copy --source instead of the mean");
  adapt_cmd->add_option("--metrics", ao.train.metrics, "append metrics as JSON lines here");
  adapt_cmd->add_option("--replay", adapt.replay,
                        "old tasks' datasets to mix in, PATH:N (first N demos), comma-separated");
  add_publish_flags(*adapt_cmd, adapt.publish);

  cli::EvalOfflineArgs offline;
  auto* offline_cmd =
      app.add_subcommand("eval-offline", "action MSE against held-out demonstrations");
  offline_cmd->add_option("--checkpoint", offline.checkpoint, "checkpoint")->required();
  offline_cmd->add_option("--data", offline.data, "HDF5 datasets, comma-separated")->required();
  offline_cmd->add_option("--windows", offline.windows, "windows to evaluate");

  cli::EvalArgs eval;
  auto* eval_cmd =
      app.add_subcommand("eval", "closed-loop evaluation in the task suite, in process");
  eval_cmd->add_option("--checkpoint", eval.checkpoint, "checkpoint")->required();
  eval_cmd->add_option("--task", eval.task, "task names or spec paths (comma-separated), or 'all'");
  eval_cmd->add_option("--episodes", eval.options.episodes, "episodes per task")
      ->check(CLI::PositiveNumber);
  eval_cmd->add_option("--seed", eval.options.seed,
                       "first episode seed (default: held out from collections)");
  eval_cmd->add_option("--top-k", eval.act.top_k, "evaluate only each request's k largest weights");
  eval_cmd->add_option("--sampler", eval.sampler, "ddim | ddpm (default: the config's)")
      ->check(CLI::IsMember({"ddim", "ddpm"}));
  eval_cmd->add_option("--denoising-steps", eval.act.steps, "inference steps (0: the config's)");
  eval_cmd->add_option("--execute", eval.options.execute,
                       "actions executed from each chunk before re-planning (0: n_action_steps)");
  eval_cmd->add_flag("--trace", eval.trace,
                     "print each act() of the first episode: observation and actions returned");
  eval_cmd->add_option("--trained-on", eval.trained_on,
                       "more datasets or checkpoints to check the seeds against (the "
                       "checkpoint's own training data is always checked)");
  eval_cmd->add_option("--json", eval.json, "write the report as JSON here");
  eval_cmd->add_option("--video", eval.film.video, "film the first episode again as an mp4");
  eval_cmd->add_option("--sheet", eval.film.sheet, "and/or as a contact-sheet PNG");
  eval_cmd->add_option("--video-size", eval.film_size, "WxH of --video/--sheet");
  eval_cmd->add_option("--video-camera", eval.film.camera,
                       "camera of --video/--sheet (default: the task's)");

  cli::PlotArgs plot;
  auto* loss_plot = app.add_subcommand("plot-loss", "training loss and validation MSE as PNG");
  loss_plot->add_option("--metrics", plot.metrics, "--metrics log of train/adapt")->required();
  auto* success_plot =
      app.add_subcommand("plot-success", "per-task success rates of evaluation reports as PNG");
  success_plot->add_option("--json", plot.reports, "eval --json reports, comma-separated")
      ->required();
  success_plot->add_option("--labels", plot.labels, "one label per report, comma-separated");
  auto* results_plot = app.add_subcommand(
      "plot-results", "one row of experiment tables (results.py JSON) across their columns as PNG");
  results_plot
      ->add_option("--json", plot.reports,
                   "tables written by bench/experiments/results.py, comma-separated")
      ->required();
  results_plot->add_option("--labels", plot.labels, "one label per table, comma-separated");
  results_plot->add_option("--row", plot.row, "the row: mean (over tasks, default) or a task");
  results_plot->add_option("--title", plot.title, "the chart's title (default: the first table's)");
  auto* weights_plot = app.add_subcommand(
      "plot-weights", "router weight of each component over one episode (in process) as PNG");
  weights_plot->add_option("--checkpoint", plot.checkpoint, "checkpoint")->required();
  weights_plot->add_option("--task", plot.task, "task name or spec path")->required();
  weights_plot->add_option("--seed", plot.seed, "episode seed");
  auto* router_plot = app.add_subcommand(
      "plot-router", "task x component heatmap of mean router weights in eval reports as PNG");
  router_plot
      ->add_option("--json", plot.reports, "fdp_learner eval --json reports, comma-separated")
      ->required();
  for (auto* cmd : {loss_plot, success_plot, results_plot, weights_plot, router_plot})
    cmd->add_option("--out", plot.out, "PNG to write")->required();

  return fdp::program::run(app, argc, argv, [&]() -> int {
    if (*eval_cmd) fdp::sim::prefer_passive_openmp_wait(argv);
    fdp::runtime::prepare_process(argv, {threads});
    torch::set_num_threads(fdp::runtime::thread_count());
    if (*toy_cmd) return cli::toy(toy);
    if (*train_cmd) return cli::train(train);
    if (*adapt_cmd) return cli::adapt(adapt);
    if (*offline_cmd) return cli::eval_offline(offline);
    if (*eval_cmd) return cli::eval(eval);
    if (*loss_plot) return cli::plot_loss(plot);
    if (*success_plot) return cli::plot_success(plot);
    if (*results_plot) return cli::plot_results(plot);
    if (*weights_plot) return cli::plot_weights(plot);
    if (*router_plot) return cli::plot_router(plot);
    return 0;
  });
}
