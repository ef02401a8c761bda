#include "sim_worker/scripted.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>

#include "common/error.h"
#include "sim_worker/task.h"

namespace fdp::sim {
namespace {

// Position and orientation of a waypoint reference in the observation.
void ref_pose(const Observation& o, pb::Waypoint::Ref ref, double pos[3], double quat[4]) {
  const double* v = o.low_dim.data();
  int off = -1, qoff = -1;
  switch (ref) {
    case pb::Waypoint::WORLD:
      break;
    case pb::Waypoint::HAND:
      off = 0;
      break;
    case pb::Waypoint::OBJ0:
      off = 4, qoff = 7;
      break;
    case pb::Waypoint::OBJ1:
      off = 11, qoff = 14;
      break;
    case pb::Waypoint::GOAL:
      off = 18;
      break;
  }
  for (int k = 0; k < 3; ++k) pos[k] = off >= 0 ? v[off + k] : 0.0;
  quat[0] = 1, quat[1] = quat[2] = quat[3] = 0;
  if (qoff >= 0) std::copy(v + qoff, v + qoff + 4, quat);
}

}  // namespace

ScriptedPolicy::ScriptedPolicy(std::string strategy) : mode_(std::move(strategy)) {}

int ScriptedPolicy::mixed_choice(const Task& task, uint64_t seed) {
  // SplitMix64 of the seed: independent of the environment's reset draws.
  uint64_t z = seed + 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  z ^= z >> 31;
  return static_cast<int>(z % static_cast<uint64_t>(task.spec().strategy_size()));
}

void ScriptedPolicy::reset(const Task& task, uint64_t seed) {
  const int idx = mode_ == "mixed" ? mixed_choice(task, seed) : task.strategy_index(mode_);
  strategy_ = &task.spec().strategy(idx);
  strategy_name_ = strategy_->name();
  waypoint_ = 0;
  steps_in_waypoint_ = 0;
  frozen_valid_ = false;
}

std::vector<Action> ScriptedPolicy::act(const std::vector<const Observation*>& history) {
  FDP_ASSERT(strategy_ != nullptr, "ScriptedPolicy::act before reset");
  FDP_ASSERT(!history.empty(), "empty observation history");
  const Observation& o = *history.back();
  const double* hand = o.low_dim.data();
  const double* goal = o.low_dim.data() + 18;

  const auto target_of = [&](const pb::Waypoint& wp, double out[3]) {
    double pos[3], quat[4];
    ref_pose(o, wp.ref(), pos, quat);
    double off[3] = {0, 0, 0};
    if (wp.offset_size() == 3) off[0] = wp.offset(0), off[1] = wp.offset(1), off[2] = wp.offset(2);
    double rotated[3] = {off[0], off[1], off[2]};
    if (wp.frame() == pb::Waypoint::FRAME_REF) {
      mju_rotVecQuat(rotated, off, quat);
    } else if (wp.frame() == pb::Waypoint::FRAME_TOWARD_GOAL) {
      double y[2] = {goal[0] - pos[0], goal[1] - pos[1]};
      const double n = std::hypot(y[0], y[1]);
      if (n > 1e-6)
        y[0] /= n, y[1] /= n;
      else
        y[0] = 0, y[1] = 1;
      // x = y cross z (points right of the push direction), z up.
      rotated[0] = off[0] * y[1] + off[1] * y[0];
      rotated[1] = -off[0] * y[0] + off[1] * y[1];
      rotated[2] = off[2];
    }
    for (int k = 0; k < 3; ++k) out[k] = pos[k] + rotated[k];
  };

  // Advance past every waypoint already reached (or timed out); the last one is held.
  const int n = strategy_->waypoint_size();
  double target[3];
  for (;;) {
    const auto& wp = strategy_->waypoint(waypoint_);
    if (wp.freeze()) {
      if (!frozen_valid_) {
        target_of(wp, frozen_target_);
        frozen_valid_ = true;
      }
      std::copy(frozen_target_, frozen_target_ + 3, target);
    } else {
      target_of(wp, target);
    }
    const double dist = std::sqrt((target[0] - hand[0]) * (target[0] - hand[0]) +
                                  (target[1] - hand[1]) * (target[1] - hand[1]) +
                                  (target[2] - hand[2]) * (target[2] - hand[2]));
    const bool reached = dist < wp.tolerance() && steps_in_waypoint_ >= wp.min_steps();
    const bool timed_out = steps_in_waypoint_ >= wp.max_steps();
    if ((reached || timed_out) && waypoint_ + 1 < n) {
      ++waypoint_;
      steps_in_waypoint_ = 0;
      frozen_valid_ = false;
      continue;
    }
    break;
  }
  const auto& wp = strategy_->waypoint(waypoint_);
  ++steps_in_waypoint_;
  double d[3] = {target[0] - hand[0], target[1] - hand[1], target[2] - hand[2]};
  const double dn = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  const double s = dn > wp.speed() ? wp.speed() / dn : 1.0;
  Action a;
  for (int k = 0; k < 3; ++k) a[k] = hand[k] + d[k] * s;
  a[3] = wp.gripper();
  return {a};
}

}  // namespace fdp::sim
