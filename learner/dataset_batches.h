#pragma once
// Demonstration windows (data::SequenceSampler) as policy training batches.
#include <torch/torch.h>

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "data/sequence_sampler.h"
#include "fdp/policy_config.pb.h"
#include "policy/policy.h"

namespace fdp::learner {

// Dataset arguments are "PATH" (every demo) or "PATH:N" (the first N demos of the split: a
// replay buffer of a few demonstrations per old task).
struct DatasetSpecs {
  std::vector<std::string> paths;
  std::map<std::string, int> max_demos;
};
DatasetSpecs parse_dataset_specs(const std::vector<std::string>& specs);

class DatasetBatches {
 public:
  // split: "train", "valid" or "" (every demo). `files` are dataset specs (see above).
  DatasetBatches(const std::vector<std::string>& files, const pb::PolicyConfig& config,
                 const std::string& split);

  size_t size() const { return sampler_->size(); }
  int obs_dim() const { return sampler_->obs_dim(); }
  int action_dim() const { return sampler_->action_dim(); }

  // `n` windows drawn uniformly with replacement; image policies: each frame randomly cropped
  // to the config's crop size (Diffusion Policy's augmentation), crops drawn from `gen` too.
  policy::TrainBatch sample(int64_t n, torch::Generator& gen) const;
  // Windows [begin, begin + n) in order (validation), whole frames.
  policy::TrainBatch range(size_t begin, size_t n) const;
  // The given windows, in that order, whole frames.
  policy::TrainBatch gather(const std::vector<size_t>& indices) const;
  // Every observation frame and action of up to `max_windows` windows, for the normaliser.
  std::pair<torch::Tensor, torch::Tensor> normaliser_samples(size_t max_windows) const;

 private:
  enum class Frames { kNone, kWhole, kRandomCrop };
  // kRandomCrop draws the crops from `gen`.
  policy::TrainBatch assemble(const std::vector<size_t>& indices, Frames frames,
                              torch::Generator* gen = nullptr) const;

  std::unique_ptr<data::SequenceSampler> sampler_;
  bool task_ids_ = false;
  bool images_ = false;
  int64_t crop_h_ = 0, crop_w_ = 0;
};

// Largest task id among (up to 4096 evenly spread) windows of the sampler.
int max_task_id(const data::SequenceSampler& sampler);

// The sampler's shapes (and image key) from a policy config.
data::SamplerConfig sampler_config(const pb::PolicyConfig& config, const std::string& split);

// Splits "a.hdf5,b.hdf5".
std::vector<std::string> split_files(const std::string& list);

}  // namespace fdp::learner
