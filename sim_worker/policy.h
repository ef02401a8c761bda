#pragma once
// The Policy interface the episode runner drives. Implementations: the scripted demonstrators
// (scripted.h) now; the remote DDS router service and the in-process LibTorch policy plug in
// behind the same interface later (fdp_sim itself links no LibTorch).
//
// Contract: at episode start the runner calls reset(task, seed); then, whenever its queue of
// actions is empty, act(history) with the last n_obs_steps() observations, oldest first (at the
// episode start the first observation is repeated to fill the history, as Diffusion Policy
// pads). act returns an action chunk of >= 1 actions which the runner executes in order (a
// diffusion policy returns its n_action_steps, e.g. 8, a scripted one returns 1).
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "sim_worker/layout.h"

namespace fdp::sim {

class Task;

// Seed of the `request_index`-th act() of an episode, for learned (diffusion) policies: the
// in-process and the router-backed evaluators both use it, so the same episode seeds draw the
// same noise and give the same actions.
inline uint64_t action_request_seed(uint64_t episode_seed, uint64_t request_index) {
  auto splitmix64 = [](uint64_t x) {
    x += 0x9e3779b97f4a7c15ULL;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
    return x ^ (x >> 31);
  };
  return splitmix64(splitmix64(episode_seed) ^ request_index);
}

using Action = std::array<double, kActionDim>;

struct Observation {
  std::array<double, kObsDim> low_dim{};  // layout in layout.h
  int task_id = 0;
  int step = 0;
  // Optional RGB image, row-major top-down, height x width x 3 (empty when not rendered).
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;
};

class Policy {
 public:
  virtual ~Policy() = default;
  virtual std::string name() const = 0;
  // Observations per act() call (Diffusion Policy: 2).
  virtual int n_obs_steps() const { return 1; }
  // Whether act() needs images (the runner then renders every observation).
  virtual bool wants_images() const { return false; }
  // A new episode of `task` begins; seed identifies the episode (policies may draw from it).
  virtual void reset(const Task& task, uint64_t seed) = 0;
  // history.size() == n_obs_steps(), oldest first. Returns >= 1 actions.
  virtual std::vector<Action> act(const std::vector<const Observation*>& history) = 0;
  // Free-form tag of the current episode recorded with it (the scripted strategy name).
  virtual std::string episode_tag() const { return ""; }

  // Acting ahead, for policies whose act() waits on another process (the router): with N > 0
  // the runner calls begin_act(history) as soon as N actions of the current chunk remain, keeps
  // executing those N, and then takes finish_act(N) as the next chunk, so the control loop need
  // not stop at a chunk edge for as long as the chunk takes to compute. Rule for the overlap:
  // the new chunk is predicted from the observations at begin_act, so its first N actions are
  // for the steps the old chunk's last N actions took: those are dropped, and the new chunk
  // starts at the step after them (nothing is blended). 0: act() when the queue is empty.
  virtual int act_ahead() const { return 0; }
  // Starts the next chunk from `history` (as act() takes it) and returns without waiting.
  virtual void begin_act(const std::vector<const Observation*>& history);
  // The chunk begun, without its first `executed` actions (steps taken since begin_act).
  virtual std::vector<Action> finish_act(int executed);
};

}  // namespace fdp::sim
