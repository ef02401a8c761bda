#include "sim_worker/chunking.h"

#include <cmath>

#include "common/error.h"

namespace fdp::sim {

ExecuteFirst::ExecuteFirst(std::unique_ptr<Policy> inner, int n) : inner_(std::move(inner)), n_(n) {
  if (n_ < 1) fail("executed actions per chunk must be >= 1, got {}", n_);
}

std::vector<Action> ExecuteFirst::act(const std::vector<const Observation*>& history) {
  auto chunk = inner_->act(history);
  if (static_cast<int>(chunk.size()) > n_) chunk.resize(n_);
  return chunk;
}

std::vector<Action> ExecuteFirst::finish_act(int executed) {
  auto chunk = inner_->finish_act(executed);
  if (static_cast<int>(chunk.size()) > n_) chunk.resize(n_);
  return chunk;
}

OpenLoopScripted::OpenLoopScripted(std::string strategy, int horizon)
    : inner_(std::move(strategy)), horizon_(horizon) {
  if (horizon_ < 1) fail("open-loop horizon must be >= 1, got {}", horizon_);
}

std::vector<Action> OpenLoopScripted::act(const std::vector<const Observation*>& history) {
  FDP_ASSERT(!history.empty(), "empty observation history");
  Observation imagined = *history.back();
  std::vector<Action> plan;
  for (int i = 0; i < horizon_; ++i) {
    const Action a = inner_.act({&imagined}).front();
    plan.push_back(a);
    // The hand follows the mocap target, which moves at most kMaxMotionPerStep a step.
    double d[3], n = 0;
    for (int k = 0; k < 3; ++k) d[k] = a[k] - imagined.low_dim[k], n += d[k] * d[k];
    n = std::sqrt(n);
    const double s = n > kMaxMotionPerStep ? kMaxMotionPerStep / n : 1.0;
    for (int k = 0; k < 3; ++k) imagined.low_dim[k] += d[k] * s;
    ++imagined.step;
  }
  return plan;
}

}  // namespace fdp::sim
