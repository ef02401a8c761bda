#pragma once
// Diffusion Policy's sequence sampler over demonstration files.
//
// Every demo of length L yields the windows starting at idx = -(n_obs_steps - 1) ..
// L - horizon + (n_action_steps - 1); frames outside [0, L) are edge-replicated (the start is
// padded with n_obs_steps - 1 copies of frame 0, the end with n_action_steps - 1 copies of the
// last frame), exactly as diffusion_policy's SequenceSampler with pad_before/pad_after.
//
//   fdp::data::SequenceSampler s({"push.hdf5", "reach.hdf5"}, {});
//   fdp::data::Window w = s.get(i);   // w.obs [n_obs_steps, obs_dim], w.actions [horizon, A]
//
// Observations are the concatenation of cfg.obs_keys (low-dim only) in that order.
#include <cstddef>
#include <map>
#include <string>
#include <vector>

namespace fdp::data {

struct SamplerConfig {
  int horizon = 16;
  int n_obs_steps = 2;
  int n_action_steps = 8;
  // Concatenated in this order; default: fdp's low-dim layout.
  std::vector<std::string> obs_keys = {"hand_pos", "gripper",   "obj0_pos", "obj0_quat",
                                       "obj1_pos", "obj1_quat", "goal_pos", "progress"};
  std::string split;  // "" every demo; else a mask name ("train", "valid")
  int task_id = -1;   // -1: each demo's task_id attribute (0 if absent); else this value
  // Per file path: use at most this many demos of the split, the first in file order (a replay
  // buffer of a few demonstrations per old task). Files not named: every demo.
  std::map<std::string, int> max_demos;
};

struct Window {
  std::vector<float> obs;      // [n_obs_steps, obs_dim], row-major
  std::vector<float> actions;  // [horizon, action_dim], row-major
  int task_id = 0;
};

class SequenceSampler {
 public:
  SequenceSampler(const std::vector<std::string>& files, SamplerConfig config);

  size_t size() const { return index_.size(); }
  Window get(size_t i) const;

  int obs_dim() const { return obs_dim_; }
  int action_dim() const { return action_dim_; }
  int num_episodes() const { return static_cast<int>(episodes_.size()); }
  const SamplerConfig& config() const { return cfg_; }

 private:
  struct Episode {
    std::vector<float> obs;      // [L, obs_dim]
    std::vector<float> actions;  // [L, action_dim]
    int length = 0;
    int task_id = 0;
  };
  struct Entry {
    int episode;
    int start;  // may be negative (start padding)
  };
  SamplerConfig cfg_;
  int obs_dim_ = 0, action_dim_ = 0;
  std::vector<Episode> episodes_;
  std::vector<Entry> index_;
};

}  // namespace fdp::data
