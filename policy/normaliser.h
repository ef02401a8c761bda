#pragma once
// Per-dimension affine normaliser, y = x * scale + offset, fitted on data:
//   limits:   to [-1, 1]: scale = 2 / (max - min), offset = -1 - scale * min; a dimension
//             whose range is below 1e-4 is centred (scale 1, offset -min), not scaled;
//   gaussian: scale = 1 / std, offset = -mean / std (std below 1e-4: scale 1).
// With a floor f > 0 (NormaliserConfig.obs_min_range) a dimension narrower than f is scaled as if
// it spanned f (limits: scale 2 / f about its midpoint; gaussian: std f / 2), and ignored
// dimensions get scale 0 and offset 0: the network sees a constant 0 there.
#include <torch/torch.h>

#include <vector>

#include "fdp/policy_config.pb.h"

namespace fdp::policy {

struct AffineNormaliser {
  torch::Tensor scale, offset;  // [D]

  static AffineNormaliser identity(int64_t dim);
  // samples [N, D]
  static AffineNormaliser fit(const torch::Tensor& samples, pb::NormaliserConfig::Mode mode,
                              const std::string& what, double min_range = 0,
                              const std::vector<int64_t>& ignore = {});
  torch::Tensor normalise(const torch::Tensor& x) const { return x * scale + offset; }
  // Actions only (an action normaliser has no zero scales).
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
