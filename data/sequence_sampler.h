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
// Observations are the concatenation of cfg.obs_keys (low-dim only) in that order. With
// cfg.image_key a window also carries that key's frames (uint8 [n_obs_steps, H, W, 3]); frames
// are read from the files as windows need them (hyperslabs, files kept open) and held in a cache
// bounded by cfg.image_cache_bytes, so a dataset of any length trains in bounded memory.
#include <cstddef>
#include <cstdint>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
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
  std::string image_key;                         // "" : no images
  size_t image_cache_bytes = size_t(512) << 20;  // decoded frames held (least recently used out)
};

struct Window {
  std::vector<float> obs;       // [n_obs_steps, obs_dim], row-major
  std::vector<float> actions;   // [horizon, action_dim], row-major
  std::vector<uint8_t> images;  // [n_obs_steps, H, W, 3] with an image key; else empty
  int task_id = 0;
};

class DatasetReader;
struct DemoInfo;

class SequenceSampler {
 public:
  SequenceSampler(const std::vector<std::string>& files, SamplerConfig config);
  ~SequenceSampler();

  size_t size() const { return index_.size(); }
  Window get(size_t i) const;

  int obs_dim() const { return obs_dim_; }
  int action_dim() const { return action_dim_; }
  int num_episodes() const { return static_cast<int>(episodes_.size()); }
  // Frame size with an image key (0 without).
  int image_height() const { return image_h_; }
  int image_width() const { return image_w_; }
  // Frames read from the files so far (cache misses), for tests and logs.
  uint64_t frames_read() const;
  const SamplerConfig& config() const { return cfg_; }

 private:
  struct Episode {
    std::vector<float> obs;      // [L, obs_dim]
    std::vector<float> actions;  // [L, action_dim]
    int length = 0;
    int task_id = 0;
    int file = 0;      // index into readers_ (images)
    std::string demo;  // its group name (images)
  };
  struct Entry {
    int episode;
    int start;  // may be negative (start padding)
  };
  SamplerConfig cfg_;
  int obs_dim_ = 0, action_dim_ = 0;
  std::vector<Episode> episodes_;
  std::vector<Entry> index_;

  void check_images(const DemoInfo& info, const std::string& where);
  // Images: the open files and the frame cache, behind one lock (HDF5 is not thread-safe).
  const std::vector<uint8_t>& frame(int episode, int t) const;
  int image_h_ = 0, image_w_ = 0;
  size_t frame_bytes_ = 0;
  std::vector<std::unique_ptr<DatasetReader>> readers_;
  mutable std::mutex image_mutex_;
  mutable std::list<std::pair<uint64_t, std::vector<uint8_t>>> lru_;  // front: most recent
  mutable std::unordered_map<uint64_t, decltype(lru_)::iterator> cached_;
  mutable uint64_t frames_read_ = 0;
};

}  // namespace fdp::data
