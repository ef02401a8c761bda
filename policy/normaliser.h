#pragma once
// Per-dimension affine normaliser, y = x * scale + offset, fitted on data:
//   limits:   to [-1, 1]: scale = 2 / (max - min), offset = -1 - scale * min; a dimension
//             whose range is below 1e-4 is centred (scale 1, offset -min), not scaled;
//   gaussian: scale = 1 / std, offset = -mean / std (std below 1e-4: scale 1).
#include <torch/torch.h>

#include "fdp/policy_config.pb.h"

namespace fdp::policy {

struct AffineNormaliser {
  torch::Tensor scale, offset;  // [D]

  static AffineNormaliser identity(int64_t dim);
  // samples [N, D]
  static AffineNormaliser fit(const torch::Tensor& samples, pb::NormaliserConfig::Mode mode,
                              const std::string& what);
  torch::Tensor normalise(const torch::Tensor& x) const { return x * scale + offset; }
  torch::Tensor unnormalise(const torch::Tensor& y) const { return (y - offset) / scale; }
};

struct Normaliser {
  AffineNormaliser obs, action;
  // A copy that shares no storage (tensors are reference-counted handles).
  Normaliser clone() const {
    return {{obs.scale.clone(), obs.offset.clone()}, {action.scale.clone(), action.offset.clone()}};
  }
};

}  // namespace fdp::policy
