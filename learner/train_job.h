#pragma once
// fdp_learner train / eval-offline: multitask training from demonstration datasets, with
// validation, periodic atomic checkpoints, a metrics log and resume after a kill.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "fdp/policy_config.pb.h"

namespace fdp::policy {
class Policy;
struct TrainStats;
}  // namespace fdp::policy

namespace fdp::learner {

struct TrainOptions {
  std::vector<std::string> data;
  std::string config;    // text-format PolicyConfig; '' = FDP K=4 low-dim default
  std::string out;       // checkpoint path (also what --resume continues from)
  int64_t steps = 2000;  // total optimisation steps (a resumed run counts its old ones)
  int64_t batch = 0;     // 0: the config's train.batch_size
  int64_t val_every = 250;
  int64_t checkpoint_every = 500;
  std::string metrics;  // JSON lines, one per logged step ('' = none)
  bool resume = false;
  uint64_t seed = 0;  // batches; also initialisation and noise when non-zero
  // Called after every optimisation step with the number of steps done (parameter streaming).
  std::function<void(policy::Policy&, int64_t)> after_step;
};

struct TrainSummary {
  int64_t first_step = 0, steps = 0;
  double seconds = 0, final_loss = 0;
  double first_val_mse = -1,
         last_val_mse = -1;  // before the first and after the last step; -1: none
};

// The config the job trains: from the file, or the default for the datasets' dimensions (a
// task embedding when the files hold several task ids); a non-zero --seed becomes its
// train.seed (initialisation and training noise).
pb::PolicyConfig training_config(const TrainOptions& options);
pb::PolicyConfig default_training_config(const TrainOptions& options);
TrainSummary run_training(const TrainOptions& options);
// One line of the --metrics log: step, loss, lr, grad_norm and (val_mse >= 0 or NaN) val_mse;
// a non-finite value (a diverged run) is null.
std::string metrics_line(int64_t step, const policy::TrainStats& stats, double val_mse);

struct AdaptJobOptions {
  std::string from;          // base checkpoint
  std::string mode;          // policy::parse_adapt_mode's names
  TrainOptions train;        // data, out, steps (counted from the base's step), ...
  int64_t source = 0;        // new-component: architecture / upcycling source
  bool copy_source = false;  // new-component: copy `source` instead of the mean
  // New-task actions beyond the base's sampler clip widen it (policy::Policy::cover_actions).
  // Off when streaming to a running graph: its router cannot change its clip, and the graph
  // and the checkpoint would then sample differently; the clipping is reported instead.
  bool widen_action_clip = true;
};
struct AdaptSummary {
  TrainSummary train;
  int64_t trainable = 0, total = 0, components = 0;
};
// Loads the base, restructures and freezes by mode (policy::Policy::adapt), keeps the base's
// normaliser (frozen components were trained on it) and trains on the new data.
AdaptSummary run_adaptation(const AdaptJobOptions& options);

struct OfflineEval {
  size_t windows = 0;
  double mse_chunk = 0, mse_executed = 0;  // per action element, environment units
};
// Action MSE of the checkpoint's act() against held-out windows ("valid" split, else all).
OfflineEval evaluate_offline(const std::string& checkpoint, const std::vector<std::string>& data,
                             int64_t max_windows, uint64_t seed);

}  // namespace fdp::learner
