#pragma once
// Env: the mutable episode state of one task (its own mjData, step counter, success flag). Many
// Envs may share one Task and run on different threads.
//
//   Env env(task);
//   Observation obs = env.reset(seed);
//   while (!env.done()) obs = env.step(action).obs;
//
// Same seed => same episode, bit for bit (reset draws from a seeded mt19937_64 with a portable
// uniform mapping; MuJoCo is deterministic on one thread).
#include <mujoco/mujoco.h>

#include <memory>
#include <random>
#include <vector>

#include "sim_worker/policy.h"
#include "sim_worker/task.h"

namespace fdp::sim {

struct StepResult {
  Observation obs;
  double reward = 0;     // 1 when the success predicate holds at this step, else 0
  bool success = false;  // predicate holds at this step
  bool done = false;     // max_steps reached
};

class Env {
 public:
  explicit Env(std::shared_ptr<const Task> task);
  ~Env();
  Env(const Env&) = delete;
  Env& operator=(const Env&) = delete;

  Observation reset(uint64_t seed);
  StepResult step(const Action& action);
  Observation observe() const;

  // Success predicate at the current state / at any step of this episode so far.
  bool success_now() const;
  bool succeeded() const { return succeeded_; }
  int first_success_step() const { return first_success_; }
  int steps() const { return steps_; }
  bool done() const { return steps_ >= task_->max_steps(); }

  // Full simulation state, enough to continue an episode exactly:
  //   [time, qpos (nq), qvel (nv), qacc_warmstart (nv), mocap_pos (3 nmocap),
  //    mocap_quat (4 nmocap), ctrl (nu)]
  std::vector<double> state() const;
  void set_state(const std::vector<double>& s);
  static int state_size(const mjModel* m);

  const Task& task() const { return *task_; }
  const std::shared_ptr<const Task>& task_ptr() const { return task_; }
  const mjModel* model() const { return task_->model(); }
  const mjData* data() const { return data_; }

 private:
  double uniform(double lo, double hi);
  void apply_gravity_compensation();

  std::shared_ptr<const Task> task_;
  mjData* data_ = nullptr;
  std::mt19937_64 rng_;
  int steps_ = 0;
  bool succeeded_ = false;
  int first_success_ = -1;
};

// Clips an action to the documented ranges (layout.h).
Action clip_action(const Action& a);

}  // namespace fdp::sim
