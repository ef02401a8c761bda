#include <cstdio>
#include <memory>

#include "learner/cli/commands.h"
#include "learner/dataset_batches.h"
#include "learner/parameter_publisher.h"

namespace fdp::learner::cli {
namespace {

// With --publish: a publisher that lives as long as the run, and the hook that streams every
// N steps (and the last) through it.
std::unique_ptr<ParameterPublisher> start_publishing(const PublishArgs& a, int64_t steps,
                                                     TrainOptions& options) {
  if (!a.publish) return nullptr;
  std::optional<transport::ModuleSigner> signer;
  if (!a.sign_key.empty()) signer = transport::ModuleSigner::load(a.sign_key);
  auto publisher = std::make_unique<ParameterPublisher>(
      a.dds.make_participant("learner", "learner"), std::move(signer));
  options.after_step = publishing_hook(*publisher, a.every, steps);
  return publisher;
}

}  // namespace

int train(TrainArgs& a) {
  a.options.data = split_files(a.data);
  const auto publisher = start_publishing(a.publish, a.options.steps, a.options);
  const auto s = run_training(a.options);
  std::printf(
      "trained steps %ld..%ld in %.1f s, loss %.4f, validation MSE %.4f -> %.4f, checkpoint %s\n",
      long(s.first_step), long(s.steps), s.seconds, s.final_loss, s.first_val_mse, s.last_val_mse,
      a.options.out.c_str());
  return 0;
}

int adapt(AdaptArgs& a) {
  auto& o = a.options;
  o.train.data = split_files(a.data);
  if (!a.replay.empty()) {
    for (const auto& r : split_files(a.replay)) o.train.data.push_back(r);
  }
  const auto publisher = start_publishing(a.publish, o.train.steps, o.train);
  if (publisher) o.widen_action_clip = false;  // the running router keeps its clip
  const auto s = run_adaptation(o);
  std::printf(
      "adapt %s: K=%ld, %ld of %ld parameters trainable (%.2f%%); steps %ld..%ld, validation "
      "MSE %.4f -> %.4f, checkpoint %s\n",
      o.mode.c_str(), long(s.components), long(s.trainable), long(s.total),
      100.0 * s.trainable / s.total, long(s.train.first_step), long(s.train.steps),
      s.train.first_val_mse, s.train.last_val_mse, o.train.out.c_str());
  return 0;
}

}  // namespace fdp::learner::cli
