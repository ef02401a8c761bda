#pragma once
// fdp_learner's subcommands: main.cc parses the command line into these arguments and calls
// one of them; each returns the exit code.
#include <cstdint>
#include <string>

#include "learner/toy_job.h"
#include "learner/train_job.h"
#include "policy/policy.h"
#include "sim_worker/evaluate.h"
#include "transport/cli.h"

namespace fdp::learner::cli {

// fdp_learner toy: FDP against a same-budget DP on the synthetic multimodal task.
struct ToyArgs {
  ToyJobOptions job;
  std::string sampler = "ddpm";
  bool no_baseline = false;
};
int toy(ToyArgs& args);

// --publish [--publish-every N] [--sign-key PEM] and the DDS flags, of train and adapt.
struct PublishArgs {
  bool publish = false;
  int64_t every = 50;
  std::string sign_key;
  transport::TransportFlags dds;
};

struct TrainArgs {
  TrainOptions options;
  std::string data;  // comma-separated
  PublishArgs publish;
};
int train(TrainArgs& args);

struct AdaptArgs {
  AdaptJobOptions options;
  std::string data, replay;  // comma-separated; replay items are PATH:N
  PublishArgs publish;
};
int adapt(AdaptArgs& args);

struct EvalOfflineArgs {
  std::string checkpoint, data;
  int64_t windows = 1024;
};
int eval_offline(const EvalOfflineArgs& args);

struct EvalArgs {
  std::string checkpoint, task = "all", json, sampler, trained_on, film_size = "320x240";
  sim::EvalOptions options;
  policy::ActOptions act;
  bool trace = false;
  sim::VideoRequest film;
};
int eval(EvalArgs& args);

// plot-loss, plot-success, plot-weights, plot-router: one PNG at `out`.
struct PlotArgs {
  std::string out, metrics, reports, labels, checkpoint, task, row = "mean", title;
  uint64_t seed = data::kFirstEvalSeed;
};
int plot_loss(const PlotArgs& args);
int plot_success(const PlotArgs& args);
int plot_results(const PlotArgs& args);
int plot_weights(const PlotArgs& args);
int plot_router(const PlotArgs& args);

}  // namespace fdp::learner::cli
