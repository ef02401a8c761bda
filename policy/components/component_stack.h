#pragma once
// A ComponentStack holds K diffusion components (epsilon-predictors) of ONE architecture with
// their weights stacked along dim 0, and evaluates them together:
//   forward(x [B, H, A], timesteps [B], cond [B, C]) -> eps [K, B, H, A].
// Components of different architectures live in different stacks (heterogeneous policies).
// Because every parameter has K in dim 0, slicing one component out (checkpoints, streaming),
// selecting a subset (top-k, masks) and freezing rows are generic here, not per architecture.
#include <torch/torch.h>

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "fdp/policy_config.pb.h"
#include "policy/named_tensors.h"

namespace fdp::policy {

// Shapes every component of a policy shares.
struct ComponentShape {
  int64_t horizon = 16;
  int64_t action_dim = 0;
  int64_t cond_dim = 0;
};

// Per-request scratch of a stack: whatever depends on c alone, computed once per request
// and reused at every denoising step (c is fixed for the whole request).
struct RequestCache {
  virtual ~RequestCache() = default;
  // The rows forward_prepared evaluates, in this order (empty: all K); set by prepare_rows.
  std::vector<int64_t> rows;
};

class ComponentStack : public torch::nn::Module {
 public:
  ComponentStack(pb::ComponentConfig config, ComponentShape shape, int64_t k)
      : config_(std::move(config)), shape_(shape), k_(k) {}

  virtual torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& timesteps,
                                const torch::Tensor& cond) = 0;

  // Inference: prepare once per request, then evaluate each denoising step. The default
  // caches nothing and calls forward().
  virtual std::unique_ptr<RequestCache> prepare(const torch::Tensor& cond) { return nullptr; }
  virtual torch::Tensor forward_prepared(const torch::Tensor& x, int64_t timestep,
                                         const torch::Tensor& cond, RequestCache* cache);
  // The same with a timestep per row of x (a router's batch holds requests at different
  // denoising steps). The default runs forward_prepared when all are equal, forward otherwise.
  virtual torch::Tensor forward_prepared_rows(const torch::Tensor& x,
                                              const std::vector<int64_t>& timesteps,
                                              const torch::Tensor& cond, RequestCache* cache);

  // A subset of rows (top-k, masks) without copying weights: forward_prepared then returns
  // [rows.size(), B, H, A]. Only the inference kernels skip the other rows' work
  // (kernels_take); on LibTorch every row is computed and the rows selected.
  std::unique_ptr<RequestCache> prepare_rows(const torch::Tensor& cond, std::vector<int64_t> rows);
  // Whether inference on x runs on nn/kernels.h (no grad, float32, batch <= kSmallGemmMaxRows).
  static bool kernels_take(const torch::Tensor& x);

  int64_t size() const { return k_; }
  const pb::ComponentConfig& config() const { return config_; }
  const ComponentShape& shape() const { return shape_; }

  // A new stack holding copies of the given rows (in that order). Gradients do not flow back.
  std::shared_ptr<ComponentStack> select(const std::vector<int64_t>& rows) const;

  // The parameters of one row, as (name, tensor) pairs; tensors are views into the stack.
  NamedTensors row_parameters(int64_t row) const;

  // Copies tensors (as returned by row_parameters) into one row. Names and shapes must match
  // exactly; `origin` names the source in the error.
  void load_row(int64_t row, const NamedTensors& params, const std::string& origin);

  // Increases whenever any parameter is modified in place (training, loading, streaming):
  // caches derived from the weights compare it.
  int64_t parameter_version() const;

  // Parameter count of one component.
  int64_t row_numel() const;

 protected:
  // The rows a request evaluates (all K when it named none), and eps [K, ...] cut to them.
  std::vector<int64_t> rows_to_evaluate(const RequestCache* cache) const;
  static torch::Tensor select_rows(const torch::Tensor& eps, const RequestCache* cache);
  // True once after any parameter changed in place since the last call: what a stack derived
  // from its weights (step terms, packed matrices) is then stale.
  bool weights_moved();

  pb::ComponentConfig config_;
  ComponentShape shape_;
  int64_t k_;

 private:
  // Every parameter, collected once (the set is fixed after construction): the version check
  // runs at every denoising step, and walking the module tree there costs microseconds.
  mutable std::vector<torch::Tensor> parameter_list_;
  mutable std::once_flag parameter_list_once_;
  int64_t derived_version_ = -1;
};

// Builds a stack of k components of the configured architecture.
std::shared_ptr<ComponentStack> make_component_stack(const pb::ComponentConfig& config,
                                                     const ComponentShape& shape, int64_t k);

// Hash of (architecture config, shape): equal hashes mean weights are interchangeable.
uint64_t architecture_hash(const pb::ComponentConfig& config, const ComponentShape& shape);

// Short human-readable architecture name, e.g. "mlp(w256,d3)".
std::string architecture_name(const pb::ComponentConfig& config);

}  // namespace fdp::policy
