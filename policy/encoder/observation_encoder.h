#pragma once
// Observation encoder: normalised observation history -> conditioning vector c [B, cond_dim].
//  - low-dim: the normalised state of each step, optionally through an MLP, flattened over
//    the observation steps; optionally a learned task-id embedding appended;
//  - image (optional): a small CNN with GroupNorm and spatial softmax per frame, fused with the
//    low-dim state of the same step. Whole frames are centre-cropped; training batches come
//    randomly cropped (learner::DatasetBatches, from the training generator).
#include <torch/torch.h>

#include "fdp/policy_config.pb.h"

namespace fdp::policy {

// One batch of observation histories, in the units the environment reports.
struct Observation {
  torch::Tensor low_dim;  // [B, To, D] float32
  torch::Tensor image;    // [B, To, 3, H, W] (or the crop size) uint8 or float in [0, 1]
  torch::Tensor task_id;  // [B] int64; undefined: none
  int64_t batch() const { return low_dim.size(0); }
};

class ObservationEncoderImpl : public torch::nn::Module {
 public:
  ObservationEncoderImpl(const pb::EncoderConfig& config, int64_t obs_dim, int64_t n_obs_steps);
  // low_dim already normalised.
  torch::Tensor forward(const torch::Tensor& low_dim, const torch::Tensor& image,
                        const torch::Tensor& task_id);
  int64_t output_dim() const { return output_dim_; }

 private:
  torch::Tensor encode_images(const torch::Tensor& image);  // [B, To, 3, H, W] -> [B, To, F]

  pb::EncoderConfig config_;
  int64_t obs_dim_, n_obs_steps_, step_dim_, output_dim_;
  torch::nn::Sequential state_mlp_{nullptr};
  torch::nn::Embedding task_embedding_{nullptr};
  torch::nn::Sequential cnn_{nullptr};
  torch::nn::Conv2d keypoints_{nullptr};
  torch::nn::Linear image_out_{nullptr};
};
TORCH_MODULE(ObservationEncoder);

}  // namespace fdp::policy
