#include "learner/train_job.h"

#include <ATen/CPUGeneratorImpl.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>

#include "common/error.h"
#include "common/json.h"
#include "common/log.h"
#include "common/progress.h"
#include "data/provenance.h"
#include "learner/dataset_batches.h"
#include "policy/config.h"
#include "policy/model.h"
#include "policy/policy.h"

namespace fdp::learner {

std::string metrics_line(int64_t step, const policy::TrainStats& st, double val_mse) {
  // A diverged run's NaN loss is written as null (NaN is not JSON).
  json::Json line = {{"step", step},
                     {"loss", json::finite(st.loss)},
                     {"lr", json::finite(st.lr)},
                     {"grad_norm", json::finite(st.grad_norm)}};
  if (val_mse >= 0 || std::isnan(val_mse)) line["val_mse"] = json::finite(val_mse);
  return json::dump(line);
}
namespace {

using Clock = std::chrono::steady_clock;

// Mean composed-noise MSE over up to 1024 validation windows, fixed noise.
double validation_mse(policy::Policy& p, const DatasetBatches& valid) {
  double sum = 0;
  size_t n = 0;
  for (size_t begin = 0; begin < std::min<size_t>(valid.size(), 1024); begin += 256) {
    auto b = valid.range(begin, 256);
    const auto m = static_cast<size_t>(b.actions.size(0));
    sum += p.eval_loss(b, 1234 + begin) * m;
    n += m;
  }
  return sum / n;
}

}  // namespace

pb::PolicyConfig training_config(const TrainOptions& o) {
  auto c = default_training_config(o);
  // One seed for the whole run: initialisation and training noise as well as the batches.
  if (o.seed != 0) c.mutable_train()->set_seed(static_cast<int64_t>(o.seed));
  return c;
}

constexpr int kTaskSlots = 16;

pb::PolicyConfig default_training_config(const TrainOptions& o) {
  if (!o.config.empty()) return policy::load_config(o.config);
  auto probe = policy::default_low_dim_config(1, 1, 4);
  data::SequenceSampler sampler(o.data, sampler_config(probe, ""));
  auto c = policy::default_low_dim_config(sampler.obs_dim(), sampler.action_dim(), 4);
  const int max_task = max_task_id(sampler);
  // Room for the suite's tasks, so adapting to another suite task needs no growth (adapt grows
  // the table for ids beyond it).
  if (o.data.size() > 1 || max_task > 0)
    c.mutable_encoder()->mutable_low_dim()->set_num_tasks(std::max(max_task + 1, kTaskSlots));
  c.mutable_train()->set_batch_size(64);  // CPU-sized
  c.mutable_train()->mutable_optimizer()->set_total_steps(o.steps);
  return c;
}

namespace {

// The datasets' (task, seed) pairs go into the checkpoint, so evaluators can tell held-out
// initial states from trained ones. A PATH:N replay counts its whole file (conservative).
void record_provenance(policy::Policy& policy, const std::vector<std::string>& files) {
  const auto seen = data::TrainingSeeds::of_datasets(parse_dataset_specs(files).paths);
  if (seen.unrecorded() > 0) {
    log::get("learner")->warn(
        "{} demos carry no task/seed attributes: evaluations can't check those initial states "
        "are held out",
        seen.unrecorded());
  }
  policy.add_training_demos(seen.to_proto());
}

// Task ids in the adaptation data that the base never trained on (by its recorded provenance;
// a base without any: ids beyond its task table). Replayed old tasks are not new. Foreign demos
// without task attributes are task 0 to the sampler and are not counted here.
std::vector<int64_t> new_task_ids(const policy::Policy& base,
                                  const std::vector<std::string>& data) {
  const auto seen = data::TrainingSeeds::of_proto(base.training_demos(), "base");
  const auto ids = data::TrainingSeeds::of_datasets(parse_dataset_specs(data).paths).task_ids();
  const auto old = seen.task_ids();
  const int rows = base.config().encoder().low_dim().num_tasks();
  std::vector<int64_t> out;
  for (int id : ids) {
    const bool known = seen.known() ? old.count(id) > 0 : id < rows;
    if (!known) out.push_back(id);
  }
  if (!out.empty())
    log::get("learner")->info("adapt: new task ids {}: their embedding rows train",
                              fmt::join(out, ", "));
  return out;
}

// New-task data outside the base normaliser's range: actions widen the sampler's clip (never
// clipped silently); observations are named, as the network extrapolates there.
void report_out_of_range(policy::Policy& policy, const std::vector<std::string>& data,
                         bool widen_clip) {
  auto [obs, act] = DatasetBatches(data, policy.config(), "train").normaliser_samples(20000);
  const auto& scheduler = policy.config().scheduler();
  const double before = scheduler.clip_range(), reach = policy.action_reach(act);
  auto log = log::get("learner");
  if (scheduler.clip_sample() && reach > before) {
    if (widen_clip) {
      policy.cover_actions(act);  // logs the widening
    } else {
      log->warn(
          "adapt: the new actions reach {:.3f} in the normaliser's units and the sampler clips at "
          "{:.3f}; a running graph's router cannot change its clip, so with --publish it stays "
          "and those actions are clipped (adapt without --publish and serve the checkpoint to "
          "widen it)",
          reach, before);
    }
  }
  const auto& n = policy.inference_model().normaliser().obs;
  auto obs_reach = std::get<0>(n.normalise(obs).abs().max(0));  // [D]
  std::vector<std::string> outside;
  for (int64_t d = 0; d < obs_reach.size(0); ++d) {
    const double r = obs_reach[d].item<double>();
    if (r > 1.0 + 1e-3) outside.push_back(fmt::format("{} (to {:.2f})", d, r));
  }
  if (!outside.empty()) {
    log->warn(
        "adapt: observation dims beyond the base normaliser's [-1, 1]: {}; the old "
        "components' inputs are unchanged, the network extrapolates there",
        fmt::join(outside, ", "));
  }
}

// The loop shared by training and adaptation: `policy` is ready (normaliser fitted or kept).
TrainSummary train_loop(policy::Policy& policy, const TrainOptions& o, const std::string& what) {
  auto log = log::get("learner");
  const auto& config = policy.config();
  DatasetBatches train(o.data, config, "train");
  std::unique_ptr<DatasetBatches> valid;
  try {
    valid = std::make_unique<DatasetBatches>(o.data, config, "valid");
  } catch (const InputError& e) {
    log->warn("no validation windows ({}); validation skipped", e.what());
  }
  const int64_t batch = o.batch > 0 ? o.batch : config.train().batch_size();
  TrainSummary s;
  s.first_step = policy.step();
  log->info("{}: {} windows ({} valid), K={}, batch {}, steps {} -> {}", what, train.size(),
            valid ? valid->size() : 0, policy.num_components(), batch, s.first_step, o.steps);
  std::ofstream metrics;
  if (!o.metrics.empty()) metrics.open(o.metrics, std::ios::app);
  // Where this run starts from, so "validation MSE a -> b" spans the whole run.
  if (valid && s.first_step < o.steps) s.first_val_mse = validation_mse(policy, *valid);
  const auto start = Clock::now();
  Progress bar(what, o.steps, s.first_step);
  double loss = 0;
  for (int64_t step = s.first_step; step < o.steps; ++step) {
    // Batches depend on (seed, step) only, so a resumed run draws what the uninterrupted one
    // would have.
    auto gen = at::make_generator<at::CPUGeneratorImpl>(o.seed * 1000003 + step);
    auto st = policy.train_step(train.sample(batch, gen));
    loss = step == s.first_step ? st.loss : 0.95 * loss + 0.05 * st.loss;
    const int64_t done = step + 1;
    const double secs = std::chrono::duration<double>(Clock::now() - start).count();
    const double rate = (done - s.first_step) / std::max(secs, 1e-9);
    bar.update(done, fmt::format("loss {:.4f}, {:.1f} steps/s", loss, rate));
    double val = -1;
    if (valid && (done % o.val_every == 0 || done == o.steps)) {
      val = validation_mse(policy, *valid);
      if (s.first_val_mse < 0) s.first_val_mse = val;
      s.last_val_mse = val;
      log->info("step {}: loss {:.4f}, validation MSE {:.4f}, {:.1f} steps/s", done, loss, val,
                rate);
    }
    if (metrics.is_open() && (val >= 0 || done % 50 == 0)) {
      metrics << metrics_line(done, st, val) << "\n";
      metrics.flush();
    }
    if (done % o.checkpoint_every == 0 || done == o.steps) policy.save(o.out);
    if (o.after_step) o.after_step(policy, done);
  }
  s.steps = policy.step();
  s.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  s.final_loss = loss;
  return s;
}

}  // namespace

TrainSummary run_training(const TrainOptions& o) {
  if (o.out.empty()) fail("train: --out is required");
  const bool resuming = o.resume && std::filesystem::exists(o.out);
  auto policy =
      resuming ? policy::Policy::load(o.out) : policy::Policy::from_config(training_config(o));
  // The LR schedule spans this run's --steps, whatever the config says.
  const int64_t length = o.steps - (policy.step() - policy.optimizer_steps());
  if (policy.config().train().optimizer().total_steps() != length) {
    log::get("learner")->info("LR schedule over {} steps (--steps), config's total_steps {}",
                              length, policy.config().train().optimizer().total_steps());
    policy.set_training_length(length);
  }
  if (resuming) {
    log::get("learner")->info("resuming from {} at step {}", o.out, policy.step());
  } else {
    auto [obs, act] = DatasetBatches(o.data, policy.config(), "train").normaliser_samples(20000);
    policy.fit_normaliser(obs, act);
  }
  record_provenance(policy, o.data);
  return train_loop(policy, o, "train");
}

AdaptSummary run_adaptation(const AdaptJobOptions& o) {
  if (o.train.out.empty()) fail("adapt: --out is required");
  auto policy = policy::Policy::load(o.from);
  policy::AdaptOptions a;
  a.source = o.source;
  a.copy_source = o.copy_source;
  a.seed = o.train.seed;
  a.new_tasks = new_task_ids(policy, o.train.data);
  report_out_of_range(policy, o.train.data, o.widen_action_clip);
  const auto report = policy.adapt(policy::parse_adapt_mode(o.mode), a);
  AdaptSummary s;
  s.trainable = report.trainable;
  s.total = report.total;
  s.components = policy.num_components();
  record_provenance(policy, o.train.data);
  TrainOptions t = o.train;
  t.steps = policy.step() + o.train.steps;  // --steps counts the adaptation's own steps
  policy.set_training_length(o.train.steps);
  s.train = train_loop(policy, t, "adapt " + o.mode);
  return s;
}

OfflineEval evaluate_offline(const std::string& checkpoint, const std::vector<std::string>& data,
                             int64_t max_windows, uint64_t seed) {
  auto policy = policy::Policy::load(checkpoint, {.training_state = false});
  std::unique_ptr<DatasetBatches> windows;
  try {
    windows = std::make_unique<DatasetBatches>(data, policy.config(), "valid");
  } catch (const InputError&) {
    windows = std::make_unique<DatasetBatches>(data, policy.config(), "");
  }
  OfflineEval r;
  const auto& c = policy.config();
  double sum_chunk = 0, sum_exec = 0;
  const size_t n = std::min(windows->size(), static_cast<size_t>(max_windows));
  std::vector<size_t> all;
  for (size_t i = 0; i < n; ++i) all.push_back(i * windows->size() / n);  // evenly spread
  for (size_t begin = 0; begin < all.size(); begin += 64) {
    std::vector<size_t> idx(all.begin() + begin, all.begin() + std::min(all.size(), begin + 64));
    auto b = windows->gather(idx);
    auto pred = policy.act(b.obs, seed + begin).actions;
    auto err = (pred - b.actions).pow(2);
    sum_chunk += err.mean().item<double>() * idx.size();
    sum_exec +=
        err.narrow(1, c.n_obs_steps() - 1, c.n_action_steps()).mean().item<double>() * idx.size();
    r.windows += idx.size();
  }
  r.mse_chunk = sum_chunk / r.windows;
  r.mse_executed = sum_exec / r.windows;
  return r;
}

}  // namespace fdp::learner
