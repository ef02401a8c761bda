#include "policy/normaliser.h"

#include <cmath>

#include "common/error.h"
#include "policy/format.h"

namespace fdp::policy {

AffineNormaliser AffineNormaliser::identity(int64_t dim) {
  return {torch::ones({dim}), torch::zeros({dim})};
}

AffineNormaliser AffineNormaliser::fit(const torch::Tensor& samples,
                                       pb::NormaliserConfig::Mode mode, const std::string& what,
                                       double min_range, const std::vector<int64_t>& ignore) {
  if (!(min_range >= 0) || !std::isfinite(min_range))
    fail("normaliser for {}: min range must be finite and >= 0, got {}", what, min_range);
  if (samples.dim() != 2 || samples.size(0) == 0) {
    fail("normaliser for {}: expected samples [N, D] with N > 0, got {}", what, samples.sizes());
  }
  if (!torch::isfinite(samples).all().item<bool>()) {
    auto bad = torch::nonzero(torch::isfinite(samples).logical_not())[0];
    fail("normaliser for {}: non-finite value at sample {}, dim {}", what, bad[0].item<int64_t>(),
         bad[1].item<int64_t>());
  }
  auto x = samples.to(torch::kFloat64);
  torch::Tensor scale, offset;
  constexpr double kEps = 1e-4;
  if (mode == pb::NormaliserConfig::LIMITS) {
    auto lo = std::get<0>(x.min(0)), hi = std::get<0>(x.max(0));
    auto range = hi - lo;
    if (min_range > 0) {
      auto narrow = range < min_range;
      scale = torch::where(narrow, torch::full_like(range, 2.0 / min_range), 2.0 / range);
      offset = -scale * (lo + hi) / 2.0;  // midpoint -> 0, as the exact fit does
    } else {
      auto flat = range < kEps;
      scale = torch::where(flat, torch::ones_like(range), 2.0 / range);
      offset = torch::where(flat, -lo, -1.0 - scale * lo);
    }
  } else {
    auto mean = x.mean(0), std = x.std(0, false);
    if (min_range > 0) {
      std = torch::clamp_min(std, min_range / 2.0);
      scale = 1.0 / std;
    } else {
      auto flat = std < kEps;
      scale = torch::where(flat, torch::ones_like(std), 1.0 / std);
    }
    offset = -mean * scale;
  }
  const int64_t dims = x.size(1);
  for (const auto d : ignore) {
    if (d < 0 || d >= dims)
      fail("normaliser for {}: ignored dimension {} outside [0, {})", what, d, dims);
    scale[d] = 0.0;
    offset[d] = 0.0;
  }
  return {scale.to(torch::kFloat32), offset.to(torch::kFloat32)};
}

}  // namespace fdp::policy
