#pragma once
// Scripted demonstrators: the strategies a task spec lists (waypoint scripts, see
// proto/fdp/task_spec.proto), executed from the low-dim observation only. One strategy is chosen
// per episode: a fixed one by name, or (mode "mixed") uniformly at random from the episode seed,
// so that demonstrations of one task form several modes.
#include <string>

#include "fdp/task_spec.pb.h"
#include "sim_worker/policy.h"

namespace fdp::sim {

class ScriptedPolicy : public Policy {
 public:
  // strategy: "mixed" or the name of one of the task's strategies (checked at reset).
  explicit ScriptedPolicy(std::string strategy = "mixed");
  std::string name() const override { return "scripted"; }
  void reset(const Task& task, uint64_t seed) override;
  std::vector<Action> act(const std::vector<const Observation*>& history) override;
  std::string episode_tag() const override { return strategy_name_; }

  // Strategy chosen by "mixed" for this task and seed.
  static int mixed_choice(const Task& task, uint64_t seed);

 private:
  std::string mode_;
  const pb::Strategy* strategy_ = nullptr;
  std::string strategy_name_;
  int waypoint_ = 0, steps_in_waypoint_ = 0;
  bool frozen_valid_ = false;
  double frozen_target_[3] = {0, 0, 0};
};

}  // namespace fdp::sim
