// fdp_learner: trains Factorized Diffusion Policies.
#include <torch/torch.h>
#include <CLI/CLI.hpp>

#include <cstdio>

#include "common/log.h"
#include "common/runtime_env.h"
#include "learner/toy_job.h"

int main(int argc, char** argv) {
  CLI::App app{"fdp_learner: train Factorized Diffusion Policies"};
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
  toy_cmd->add_option("--sampler", sampler, "sampler for evaluation")->check(CLI::IsMember({"ddpm", "ddim"}));
  bool no_baseline = false;
  toy_cmd->add_flag("--no-baseline", no_baseline, "skip the DP baseline");

  CLI11_PARSE(app, argc, argv);
  fdp::runtime::prepare_process(argv, {threads});
  torch::set_num_threads(fdp::runtime::thread_count());
  try {
    if (*toy_cmd) {
      toy.baseline = !no_baseline;
      toy.ddpm = sampler == "ddpm";
      std::fputs(fdp::learner::format_report(fdp::learner::run_toy_job(toy)).c_str(), stdout);
    }
  } catch (const std::exception& e) {
    fdp::log::get("learner")->error("{}", e.what());
    return 1;
  }
  return 0;
}
