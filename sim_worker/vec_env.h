#pragma once
// VecEnv: N environments of one task stepped in lockstep, in parallel (OpenMP, one mjData per
// environment). For policies that batch their requests (one action request for all N
// environments, as the router service does).
//
//   VecEnv envs(task, 8);
//   auto obs = envs.reset(seed);             // env i gets seed + i
//   auto results = envs.step(actions);       // actions.size() == 8
#include <memory>
#include <vector>

#include "sim_worker/env.h"

namespace fdp::sim {

class VecEnv {
 public:
  VecEnv(std::shared_ptr<const Task> task, int n, int threads = 0);
  int size() const { return static_cast<int>(envs_.size()); }
  std::vector<Observation> reset(uint64_t seed);
  // Steps every environment that is not done (a done one returns its last observation with
  // done = true and is not stepped).
  std::vector<StepResult> step(const std::vector<Action>& actions);
  Env& env(int i) { return *envs_.at(i); }
  bool all_done() const;

 private:
  std::vector<std::unique_ptr<Env>> envs_;
  int threads_;
};

}  // namespace fdp::sim
