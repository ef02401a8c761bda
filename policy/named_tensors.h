#pragma once
// Parameters as ordered (name, tensor) pairs: how modules are stored in checkpoints, streamed
// and copied between models.
#include <torch/torch.h>

#include <string>
#include <utility>
#include <vector>

namespace fdp::policy {

using NamedTensors = std::vector<std::pair<std::string, torch::Tensor>>;

// Copies src into dst in place. Count, names and shapes must match; errors name `origin`.
void copy_named(const NamedTensors& dst, const NamedTensors& src, const std::string& origin);

}  // namespace fdp::policy
