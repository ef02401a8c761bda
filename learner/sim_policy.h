#pragma once
// A checkpoint as an fdp::sim::Policy, in process (no DDS): `fdp_learner eval`.
#include <functional>
#include <memory>
#include <string>

#include "policy/policy.h"
#include "sim_worker/evaluate.h"
#include "sim_worker/policy.h"

namespace fdp::learner {

class InProcessPolicy : public sim::Policy {
 public:
  InProcessPolicy(std::shared_ptr<policy::Policy> policy, std::string name,
                  policy::ActOptions options);
  std::string name() const override { return name_; }
  int n_obs_steps() const override { return policy_->config().n_obs_steps(); }
  bool wants_images() const override { return policy_->config().encoder().has_image(); }
  void reset(const sim::Task& task, uint64_t seed) override;
  std::vector<sim::Action> act(const std::vector<const sim::Observation*>& history) override;
  const std::string& task() const { return task_; }  // of the episode under way

  // Called after every act() with the environment step and the router weights applied [K]
  // (the router-weights plot).
  std::function<void(int step, const std::vector<double>& weights)> on_weights;
  // Called after every act() with its wall time in seconds (evaluation latency figures).
  std::function<void(double seconds)> on_latency;
  // Called after every act() with the newest observation and the actions returned (traces).
  std::function<void(const sim::Observation&, const std::vector<sim::Action>&)> on_act;

 private:
  std::shared_ptr<policy::Policy> policy_;
  std::string name_;
  policy::ActOptions options_;
  uint64_t seed_ = 0, calls_ = 0;
  std::string task_;
};

// An image policy's episodes render every observation at its config's frame size and camera:
// sets them in `options` unless it names them already. Nothing for a low-dim policy.
void render_for(const policy::Policy& policy, sim::EvalOptions& options);

// `fdp_learner eval`: the checkpoint in process on `tasks`, its seeds checked against the
// checkpoint's own training data and `trained_on` (datasets or checkpoints). The report's metrics
// hold act() latency percentiles and each task's mean applied router weights
// ("router_weight.TASK.I", over every act() of its episodes: the task x component heatmap);
// `trace` prints every act() of the first episode. An image policy's episodes are rendered at
// its config's frame size from its config's camera (unless `options` names them). `film`: the
// first task's first episode is run again and filmed (sim::record_episode).
sim::EvalReport evaluate_checkpoint(const std::string& checkpoint,
                                    const std::vector<std::shared_ptr<const sim::Task>>& tasks,
                                    sim::EvalOptions options, const policy::ActOptions& act,
                                    bool trace, const std::vector<std::string>& trained_on,
                                    const sim::VideoRequest& film = {});

// fdp_learner plot-weights: one episode of `task` (seed `seed`) with the checkpoint in process,
// the router weights of each act() as a line per component.
void write_router_weights_plot(const std::string& checkpoint,
                               const std::shared_ptr<const sim::Task>& task, uint64_t seed,
                               const std::string& png);

}  // namespace fdp::learner
