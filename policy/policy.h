#pragma once
// fdp::policy — the Factorized Diffusion Policy, in process (no DDS).
//
//   auto policy = Policy::from_config(load_config("fdp_k4.pbtxt"));
//   policy.fit_normaliser(all_obs, all_actions);
//   for (...) policy.train_step(batch);
//   policy.save("ckpt.pb");
//   auto p = Policy::load("ckpt.pb");
//   ActResult r = p.act(obs, /*seed=*/7, {.top_k = 2});   // r.actions [B, H, A]
//
// A policy is K diffusion components (epsilon-predictors) whose noise predictions are summed
// with weights from an observation-conditioned router: eps = sum_i w_i(c) eps_i(a^k, c, k).
// The weights are computed once per act() and reused at every denoising step.
#include <torch/torch.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "fdp/policy_config.pb.h"
#include "policy/checkpoint.h"
#include "policy/diffusion/sampler.h"
#include "policy/encoder/observation_encoder.h"

namespace fdp::policy {

class PolicyModel;

struct ActOptions {
  int64_t top_k = 0;          // > 0: keep each sample's k largest weights
  std::vector<int64_t> mask;  // components never evaluated (lesions)
  int64_t steps = 0;          // 0: the config's inference steps
  bool ddpm = false;          // DDPM instead of the config's sampler
};

struct ActResult {
  torch::Tensor actions;            // [B, H, A] the whole chunk, environment units
  torch::Tensor executed;           // [B, n_action_steps, A] from obs step To-1 on
  torch::Tensor router_weights;     // [B, K] as the router computed them
  torch::Tensor weights;            // [B, K] as applied (top-k / mask, renormalised)
  std::vector<int64_t> components;  // components evaluated
};

struct TrainBatch {
  Observation obs;        // environment units
  torch::Tensor actions;  // [B, H, A] environment units
};

struct TrainStats {
  int64_t step = 0;
  double loss = 0, lr = 0, grad_norm = 0;
};

// What trains: the router; the router and the encoder; one new component and the router (the
// encoder frozen, as the paper's module count reads); the same with the encoder (its 27% fraction
// implies the encoder trains); everything.
enum class AdaptMode { kRouter, kRouterEncoder, kNewComponent, kNewComponentEncoder, kFull };
// router | router+encoder | new-component | new-component+encoder | full
AdaptMode parse_adapt_mode(const std::string& name);
bool adds_component(AdaptMode mode);
std::string adapt_mode_name(AdaptMode mode);

struct AdaptOptions {
  // new-component: the new component copies the architecture of `source`, and is
  // initialised as the mean of the existing components of that architecture plus
  // U[0, noise) (upcycling) when `copy_source` is false, else as a copy of `source`.
  int64_t source = 0;
  bool copy_source = false;
  double noise = 0.01;
  uint64_t seed = 0;
  // Task ids the adaptation data brings that the base was never trained on. Their rows of the
  // task embedding train in every mode, even where the encoder is frozen (its other parameters
  // and the old rows stay unchanged); the table grows when an id is beyond it, new rows
  // starting as the mean of the old ones.
  std::vector<int64_t> new_tasks;
};

struct ParameterReport {
  int64_t trainable = 0, total = 0;
  double fraction() const { return total ? double(trainable) / double(total) : 0.0; }
};

struct LoadOptions {
  // false: only what inference needs (the EMA model and the normaliser; for a U-Net K=4
  // checkpoint a quarter of the file): the raw weights, optimiser moments and noise state are
  // not read, and train_step refuses. What the router service loads.
  bool training_state = true;
};

class Policy {
 public:
  static Policy from_config(const pb::PolicyConfig& config);
  // Loads every module; errors name the file, the module and the mismatching field.
  static Policy load(const std::string& path, const LoadOptions& options = {});

  Policy(Policy&&) noexcept;
  Policy& operator=(Policy&&) noexcept;
  ~Policy();

  const pb::PolicyConfig& config() const;
  int64_t num_components() const;

  // --- inference (uses the EMA weights) ---
  ActResult act(const Observation& obs, uint64_t seed, const ActOptions& options = {});
  // Conditioning and router weights only (the router service's first half of act()).
  torch::Tensor encode(const Observation& obs);
  torch::Tensor route(const torch::Tensor& cond);
  // In-process score function over this policy's components (EMA weights).
  std::unique_ptr<ScoreFunction> score_function();
  const NoiseSchedule& schedule() const;

  // --- training ---
  // Fits the observation/action normalisers (samples [N, D], [N, A]).
  void fit_normaliser(const torch::Tensor& obs, const torch::Tensor& actions);
  TrainStats train_step(const TrainBatch& batch);
  // Mean composed-noise MSE on a batch, no update (validation).
  double eval_loss(const TrainBatch& batch, uint64_t seed);
  int64_t step() const;
  // Optimiser steps since training began or the last adaptation (adapt() restarts AdamW): the
  // step the LR schedule and the EMA warm-up follow.
  int64_t optimizer_steps() const;
  // The LR schedule (warm-up, then cosine to 0) spans this many optimiser steps.
  void set_training_length(int64_t steps);
  // Widens the sampler's clip on normalised actions (scheduler.clip_range) to cover `actions`
  // [N, A] in environment units, and returns the clip. Adaptation data beyond the base
  // normaliser's range would otherwise be clipped at every denoising step; the normaliser itself
  // stays, so the old components see what they saw before.
  double cover_actions(const torch::Tensor& actions);
  // How far `actions` [N, A] (environment units) reach in the normaliser's units: max |y|.
  double action_reach(const torch::Tensor& actions) const;

  // --- adaptation and freezing ---
  // Restructures (new-component adds one) and sets which parameters train.
  ParameterReport adapt(AdaptMode mode, const AdaptOptions& options = {});
  void set_component_frozen(int64_t component, bool frozen);
  // Serving side of new-component adaptation (the router service): adds one component per entry
  // of `sources`, each with that component's architecture and (placeholder) weights, and
  // installs `router`, the streamed router for the grown policy. Nothing changes if `router`
  // does not fit the grown shape. The added components are frozen.
  void grow_served(const std::vector<int64_t>& sources, const NamedTensors& router,
                   const std::string& origin);
  bool component_frozen(int64_t component) const;
  ParameterReport parameter_report() const;

  // --- checkpoints and parameter streaming ---
  void save(const std::string& path) const;  // atomic (temp file + rename)
  // The (task, seeds, dataset) of every dataset trained or adapted on, saved in the header so
  // evaluators can check that their initial states are held out (data/provenance.h).
  const std::vector<pb::DemoProvenance>& training_demos() const;
  void add_training_demos(const std::vector<pb::DemoProvenance>& demos);
  // "encoder", "router", "component.<i>": the modules a checkpoint stores and the learner
  // streams. inference_module() is one of them as stored (inference weights, architecture hash,
  // version = the step it last changed, frozen flag).
  std::vector<std::string> module_names() const;
  checkpoint::Module inference_module(const std::string& name) const;

  // Live model (EMA weights if enabled, else the trained ones), for tests and tools.
  PolicyModel& inference_model();
  PolicyModel& trained_model();

 private:
  struct State;
  explicit Policy(std::unique_ptr<State> state);
  // Grows the task table to hold `ids` and lets their rows train (AdaptOptions::new_tasks).
  void prepare_new_tasks(const std::vector<int64_t>& ids);
  std::unique_ptr<State> s_;
};

}  // namespace fdp::policy
