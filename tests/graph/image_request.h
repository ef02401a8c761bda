#pragma once
// An image policy's request for graph tests (two observation rows and two random RGB frames of
// side x side), and the observation the in-process policy takes for the same request.
#include <torch/torch.h>

#include <cstdint>
#include <random>
#include <vector>

#include "policy/policy.h"
#include "tests/graph/graph_harness.h"
#include "transport/messages.h"

namespace fdp::testing {

inline transport::ActionRequest random_image_request(uint64_t observation_seed, unsigned frame_seed,
                                                     int64_t side, uint64_t seed) {
  transport::ActionRequest req;
  req.observation = random_observation(observation_seed);
  req.observation_dims = {2, 22};
  std::mt19937 gen(frame_seed);
  req.image.resize(static_cast<size_t>(2 * side * side * 3));
  for (auto& px : req.image) px = static_cast<uint8_t>(gen());
  req.image_dims = {2, static_cast<uint32_t>(side), static_cast<uint32_t>(side), 3};
  req.seed = seed;
  return req;
}

// Frames HWC -> CHW, as the router's request parser and InProcessPolicy hand them on.
inline policy::Observation in_process_observation(const transport::ActionRequest& req) {
  const int64_t side = req.image_dims.at(1);
  policy::Observation ob;
  ob.low_dim = torch::tensor(req.observation).reshape({1, 2, 22});
  ob.image = torch::tensor(std::vector<uint8_t>(req.image.begin(), req.image.end()))
                 .reshape({1, 2, side, side, 3})
                 .permute({0, 1, 4, 2, 3});
  return ob;
}

}  // namespace fdp::testing
