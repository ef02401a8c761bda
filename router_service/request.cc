#include "router_service/request.h"

#include <fmt/format.h>

#include <cmath>

#include "common/error.h"

namespace fdp::router {

ParsedRequest parse_request(const transport::ActionRequest& r, const pb::PolicyConfig& c) {
  const int64_t to = c.n_obs_steps(), d = c.obs_dim();
  const auto& dims = r.observation_dims;
  ParsedRequest p;
  if (dims.size() == 2 && dims[0] == to && dims[1] == d) {
    p.rows = 1;
  } else if (dims.size() == 3 && dims[0] >= 1 && dims[1] == to && dims[2] == d) {
    if (dims[0] > kMaxRequestRows) {
      fail("observation_dims [{}]: a batch of {} observations, at most {} per request",
           fmt::join(dims, ","), dims[0], kMaxRequestRows);
    }
    p.rows = dims[0];
    p.batched = true;
  } else {
    fail("observation_dims [{}]: expected [{}, {}] (n_obs_steps, obs_dim) or [batch, {}, {}]",
         fmt::join(dims, ","), to, d, to, d);
  }
  if (static_cast<int64_t>(r.observation.size()) != p.rows * to * d) {
    fail("observation has {} values, observation_dims [{}] needs {}", r.observation.size(),
         fmt::join(dims, ","), p.rows * to * d);
  }
  for (size_t i = 0; i < r.observation.size(); ++i) {
    if (!std::isfinite(r.observation[i])) {
      fail("observation value {} (row {}, step {}, dim {}) is {}", i, i / (to * d), (i / d) % to,
           i % d, r.observation[i]);
    }
  }
  p.obs.low_dim = torch::tensor(r.observation).reshape({p.rows, to, d});
  const int64_t num_tasks = c.encoder().low_dim().num_tasks();
  if (num_tasks > 0) {
    if (r.task_id >= num_tasks) {
      fail("task_id {}: the policy knows tasks 0..{}", r.task_id, num_tasks - 1);
    }
    p.obs.task_id = torch::full({p.rows}, static_cast<int64_t>(r.task_id), torch::kInt64);
  }
  if (c.encoder().has_image()) {
    const auto& ic = c.encoder().image();
    const std::vector<int64_t> id(r.image_dims.begin(), r.image_dims.end());
    const bool ok2 = id.size() == 4 && !p.batched && id[0] == to && id[1] == ic.height() &&
                     id[2] == ic.width() && id[3] == 3;
    const bool ok3 = id.size() == 5 && p.batched && id[0] == p.rows && id[1] == to &&
                     id[2] == ic.height() && id[3] == ic.width() && id[4] == 3;
    if (!ok2 && !ok3) {
      fail("image_dims [{}]: this policy needs RGB images [{}{}, {}, {}, 3]", fmt::join(id, ","),
           p.batched ? fmt::format("{}, ", p.rows) : "", to, ic.height(), ic.width());
    }
    const int64_t bytes = p.rows * to * ic.height() * ic.width() * 3;
    if (static_cast<int64_t>(r.image.size()) != bytes) {
      fail("image has {} bytes, image_dims [{}] needs {}", r.image.size(), fmt::join(id, ","),
           bytes);
    }
    p.obs.image = torch::tensor(std::vector<uint8_t>(r.image.begin(), r.image.end()))
                      .reshape({p.rows, to, ic.height(), ic.width(), 3})
                      .permute({0, 1, 4, 2, 3})
                      .contiguous();
  }
  return p;
}

}  // namespace fdp::router
