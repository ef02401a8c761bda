#pragma once
// An ActionRequest as a hostile client may send it, checked and turned into the policy's
// observation tensors: every count, shape and value is validated before anything is
// allocated from it, and a refusal is an InputError naming the offending field.
#include <cstdint>

#include "fdp/policy_config.pb.h"
#include "policy/policy.h"
#include "transport/messages.h"

namespace fdp::router {

// Observations one request may carry ([batch, n_obs_steps, obs_dim]): a vectorised client's
// batch, not a way to make the router compute without bound.
inline constexpr int64_t kMaxRequestRows = 1024;

struct ParsedRequest {
  policy::Observation obs;
  int64_t rows = 1;
  bool batched = false;  // dims carried a leading batch dimension
};

ParsedRequest parse_request(const transport::ActionRequest& r, const pb::PolicyConfig& c);

}  // namespace fdp::router
