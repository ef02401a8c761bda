#include "policy/named_tensors.h"

#include "common/error.h"
#include "policy/format.h"

namespace fdp::policy {

void copy_named(const NamedTensors& dst, const NamedTensors& src, const std::string& origin) {
  if (dst.size() != src.size())
    fail("{}: expected {} tensors, got {}", origin, dst.size(), src.size());
  // Check everything before copying anything: a bad module must leave dst untouched.
  for (size_t i = 0; i < dst.size(); ++i) {
    if (dst[i].first != src[i].first) {
      fail("{}: tensor {} is '{}', expected '{}'", origin, i, src[i].first, dst[i].first);
    }
    if (dst[i].second.sizes() != src[i].second.sizes()) {
      fail("{}: tensor '{}' has shape {}, expected {}", origin, dst[i].first, src[i].second.sizes(),
           dst[i].second.sizes());
    }
    // Weights with NaN or Inf would answer every request with NaN.
    const auto bad = (~torch::isfinite(src[i].second)).flatten().nonzero();
    if (bad.numel() > 0) {
      fail("{}: tensor '{}' holds {} NaN or Inf values (the first at flat index {})", origin,
           dst[i].first, bad.size(0), bad[0][0].item<int64_t>());
    }
  }
  torch::NoGradGuard no_grad;
  for (size_t i = 0; i < dst.size(); ++i) dst[i].second.copy_(src[i].second);
}

}  // namespace fdp::policy
