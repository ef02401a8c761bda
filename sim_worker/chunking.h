#pragma once
// How action chunks are executed: the closed-loop knobs an evaluation can turn without
// retraining, as Policy wrappers so every evaluator (scripted, in process, router) shares them.
//
//   ExecuteFirst(p, n)   runs only the first n actions of each chunk p returns, then asks p
//                        again (a diffusion policy re-plans every n steps instead of its
//                        n_action_steps).
//   OpenLoopScripted(s, n)  the scripted demonstrator planning n steps from one observation,
//                        open loop, as a diffusion policy's chunk is: it imagines the hand
//                        following each commanded target (kMaxMotionPerStep a step) and
//                        everything else frozen. Measures what chunked execution costs the
//                        demonstrator itself.
#include <memory>

#include "sim_worker/policy.h"
#include "sim_worker/scripted.h"

namespace fdp::sim {

class ExecuteFirst : public Policy {
 public:
  ExecuteFirst(std::unique_ptr<Policy> inner, int n);
  std::string name() const override { return inner_->name(); }
  int n_obs_steps() const override { return inner_->n_obs_steps(); }
  bool wants_images() const override { return inner_->wants_images(); }
  void reset(const Task& task, uint64_t seed) override { inner_->reset(task, seed); }
  std::vector<Action> act(const std::vector<const Observation*>& history) override;
  std::string episode_tag() const override { return inner_->episode_tag(); }
  int act_ahead() const override { return inner_->act_ahead(); }
  void begin_act(const std::vector<const Observation*>& history) override {
    inner_->begin_act(history);
  }
  std::vector<Action> finish_act(int executed) override;

 private:
  std::unique_ptr<Policy> inner_;
  int n_;
};

class OpenLoopScripted : public Policy {
 public:
  OpenLoopScripted(std::string strategy, int horizon);
  std::string name() const override { return "scripted"; }
  void reset(const Task& task, uint64_t seed) override { inner_.reset(task, seed); }
  std::vector<Action> act(const std::vector<const Observation*>& history) override;
  std::string episode_tag() const override { return inner_.episode_tag(); }

 private:
  ScriptedPolicy inner_;
  int horizon_;
};

// A policy factory with `execute` > 0 wrapped in ExecuteFirst (0: unchanged).
template <class Factory>
auto executing_first(Factory make, int execute) {
  return [make, execute]() -> std::unique_ptr<Policy> {
    auto p = make();
    if (execute <= 0) return p;
    return std::make_unique<ExecuteFirst>(std::move(p), execute);
  };
}

}  // namespace fdp::sim
