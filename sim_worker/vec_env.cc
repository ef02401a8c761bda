#include "sim_worker/vec_env.h"

#include <omp.h>

#include "common/error.h"

namespace fdp::sim {

VecEnv::VecEnv(std::shared_ptr<const Task> task, int n, int threads)
    : threads_(threads > 0 ? threads : omp_get_max_threads()) {
  if (n <= 0) fail("VecEnv of task {}: need at least one environment, got {}", task->name(), n);
  for (int i = 0; i < n; ++i) envs_.push_back(std::make_unique<Env>(task));
}

std::vector<Observation> VecEnv::reset(uint64_t seed) {
  std::vector<Observation> out(envs_.size());
  const int n = size();
#pragma omp parallel for num_threads(threads_) schedule(static)
  for (int i = 0; i < n; ++i) out[i] = envs_[i]->reset(seed + i);
  return out;
}

std::vector<StepResult> VecEnv::step(const std::vector<Action>& actions) {
  if (actions.size() != envs_.size())
    fail("VecEnv of task {}: {} actions for {} environments", envs_[0]->task().name(),
         actions.size(), envs_.size());
  std::vector<StepResult> out(envs_.size());
  const int n = size();
#pragma omp parallel for num_threads(threads_) schedule(static)
  for (int i = 0; i < n; ++i) {
    if (envs_[i]->done()) {
      out[i].obs = envs_[i]->observe();
      out[i].done = true;
      out[i].success = envs_[i]->success_now();
      out[i].reward = out[i].success ? 1.0 : 0.0;
    } else {
      out[i] = envs_[i]->step(actions[i]);
    }
  }
  return out;
}

bool VecEnv::all_done() const {
  for (const auto& e : envs_)
    if (!e->done()) return false;
  return true;
}

}  // namespace fdp::sim
