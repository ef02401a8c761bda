#include "policy/policy.h"

#include <ATen/CPUGeneratorImpl.h>

#include <algorithm>
#include <map>
#include <set>

#include "common/error.h"
#include "common/log.h"
#include "policy/checkpoint.h"
#include "policy/config.h"
#include "policy/format.h"
#include "policy/model.h"
#include "policy/train/optimizer.h"

namespace fdp::policy {

struct Policy::State {
  explicit State(const pb::PolicyConfig& c)
      : config(c),
        schedule(c.scheduler()),
        model(std::make_unique<PolicyModel>(c)),
        frozen(c.components_size(), false) {
    if (c.train().ema().enabled()) {
      ema = std::make_unique<PolicyModel>(c);
      ema->copy_from(*model);
      ema->train(false);
    }
    gen = at::make_generator<at::CPUGeneratorImpl>(c.train().seed());
  }

  PolicyModel& inference() { return ema ? *ema : *model; }
  bool inference_only = false;  // loaded without the training state (LoadOptions)

  // Trainable tensors of `m` under the current frozen flags, in a fixed order.
  std::vector<TrainableTensor> trainable(PolicyModel& m) const {
    std::vector<TrainableTensor> out;
    for (auto& p : m.encoder()->named_parameters()) {
      if (!encoder_frozen) {
        out.push_back({p.value(), {}, true, "encoder/" + p.key()});
      } else if (p.key() == kTaskTable && !new_task_rows.empty()) {
        auto mask = torch::zeros({p.value().size(0)}, torch::kBool);
        for (auto r : new_task_rows) mask[r] = true;
        out.push_back({p.value(), mask, true, "encoder/" + p.key()});
      }
    }
    if (!router_frozen) {
      for (auto& p : m.router()->named_parameters()) {
        out.push_back({p.value(), {}, false, "router/" + p.key()});
      }
    }
    for (size_t gi = 0; gi < m.groups().size(); ++gi) {
      const auto& g = m.groups()[gi];
      std::vector<uint8_t> rows;
      for (auto member : g.members) rows.push_back(!frozen[member]);
      const bool all = std::all_of(rows.begin(), rows.end(), [](uint8_t r) { return r; });
      const bool none = std::none_of(rows.begin(), rows.end(), [](uint8_t r) { return r; });
      if (none) continue;
      auto mask =
          all ? torch::Tensor()
              : torch::tensor(std::vector<int64_t>(rows.begin(), rows.end())).to(torch::kBool);
      for (auto& p : g.stack->named_parameters()) {
        out.push_back({p.value(), mask, false, fmt::format("group{}/{}", gi, p.key())});
      }
    }
    return out;
  }

  void rebuild_optimizer() {
    // Frozen parameters also stop taking gradients where a whole tensor is frozen.
    for (auto& p : model->encoder()->named_parameters()) {
      p.value().set_requires_grad(!encoder_frozen ||
                                  (p.key() == kTaskTable && !new_task_rows.empty()));
    }
    for (auto& p : model->router()->parameters()) p.set_requires_grad(!router_frozen);
    for (const auto& g : model->groups()) {
      bool any = false;
      for (auto member : g.members) any |= !frozen[member];
      for (auto& p : g.stack->parameters()) p.set_requires_grad(any);
    }
    live_tensors = trainable(*model);
    if (ema) ema_tensors = trainable(*ema);
    optimizer = std::make_unique<MaskedAdamW>(live_tensors, config.train().optimizer(), moments);
  }

  uint64_t module_version(const std::string& name) const {
    auto it = versions.find(name);
    return it == versions.end() ? 0 : it->second;
  }
  checkpoint::Module module(const std::string& name, const PolicyModel& m) const {
    checkpoint::Module mod;
    mod.name = name;
    const int64_t c = component_of_module(name);
    mod.arch_hash = c >= 0 ? architecture_hash(config.components(c), m.shape()) : 0;
    mod.param_version = module_version(name);
    mod.frozen = module_frozen(name);
    mod.tensors = m.module_parameters(name);
    return mod;
  }
  bool module_frozen(const std::string& name) const {
    // An encoder frozen but for new tasks' rows still changes (and is streamed).
    if (name == "encoder") return encoder_frozen && new_task_rows.empty();
    if (name == "router") return router_frozen;
    const int64_t c = component_of_module(name);
    return c >= 0 && frozen[c];
  }

  pb::PolicyConfig config;
  NoiseSchedule schedule;
  std::unique_ptr<PolicyModel> model, ema;
  std::vector<bool> frozen;
  bool encoder_frozen = false, router_frozen = false;
  std::unique_ptr<MaskedAdamW> optimizer;
  AdamMoments moments;  // outlives optimizer rebuilds; checkpointed
  std::vector<TrainableTensor> live_tensors, ema_tensors;
  std::map<std::string, uint64_t> versions;  // step at which each module last changed
  int64_t step = 0;
  torch::Generator gen;
  std::vector<pb::DemoProvenance> training_demos;  // what it was trained on (checkpointed)
  // Rows of the task table that train while the encoder is frozen (adaptation to new tasks).
  std::vector<int64_t> new_task_rows;
  static constexpr const char* kTaskTable = "task_embedding.weight";
};

namespace {

// Score function over a model's components: prepares each stack's per-request cache once per
// request. A subset of a stack's rows (top-k, masks) is evaluated in place when the inference
// kernels take the batch, and from a copy of those rows otherwise (LibTorch computes every row
// of a stack), made once per component set.
class LocalScoreFunction : public ScoreFunction {
 public:
  explicit LocalScoreFunction(PolicyModel& model) : model_(model) {}

  void prepare(const torch::Tensor& cond, const std::vector<int64_t>& components) override {
    const bool in_place = ComponentStack::kernels_take(cond);
    if (components != prepared_ || in_place != in_place_ || weights_changed())
      select(components, in_place);
    for (auto& p : parts_)
      p.cache = p.rows.empty() ? p.stack->prepare(cond) : p.stack->prepare_rows(cond, p.rows);
    cond_ = cond;
  }

  torch::Tensor operator()(const torch::Tensor& x, int64_t timestep, const torch::Tensor& cond,
                           const std::vector<int64_t>& components) override {
    if (components != prepared_ || !cond_.is_same(cond)) prepare(cond, components);
    if (parts_.size() == 1 && parts_[0].positions.size() == components.size()) {
      return parts_[0].stack->forward_prepared(x, timestep, cond, parts_[0].cache.get());
    }
    std::vector<torch::Tensor> out(components.size());
    for (auto& p : parts_) {
      auto eps = p.stack->forward_prepared(x, timestep, cond, p.cache.get());
      for (size_t r = 0; r < p.positions.size(); ++r) out[p.positions[r]] = eps[r];
    }
    return torch::stack(out);
  }

 private:
  struct Part {
    std::shared_ptr<ComponentStack> stack;
    std::vector<int64_t> rows;      // rows of `stack` to evaluate (empty: all)
    std::vector<size_t> positions;  // where each row goes in the output
    std::unique_ptr<RequestCache> cache;
    const ComponentStack* source;  // the model's stack the part was selected from
    int64_t source_version;
  };

  // A selected copy is stale once the model's weights moved (training, streaming).
  bool weights_changed() const {
    for (const auto& p : parts_) {
      if (p.stack.get() != p.source && p.source->parameter_version() != p.source_version)
        return true;
    }
    return false;
  }

  void select(const std::vector<int64_t>& components, bool in_place) {
    parts_.clear();
    const auto& groups = model_.groups();
    std::vector<std::vector<int64_t>> rows(groups.size());
    std::vector<std::vector<size_t>> pos(groups.size());
    for (size_t i = 0; i < components.size(); ++i) {
      auto s = model_.slot(components[i]);
      rows[s.group].push_back(s.row);
      pos[s.group].push_back(i);
    }
    for (size_t g = 0; g < groups.size(); ++g) {
      if (rows[g].empty()) continue;
      const bool whole = static_cast<int64_t>(rows[g].size()) == groups[g].stack->size() &&
                         std::is_sorted(rows[g].begin(), rows[g].end());
      const auto& src = groups[g].stack;
      if (whole) {
        parts_.push_back({src, {}, pos[g], nullptr, src.get(), src->parameter_version()});
      } else if (in_place) {
        parts_.push_back({src, rows[g], pos[g], nullptr, src.get(), src->parameter_version()});
      } else {
        parts_.push_back(
            {src->select(rows[g]), {}, pos[g], nullptr, src.get(), src->parameter_version()});
      }
    }
    prepared_ = components;
    in_place_ = in_place;
  }

  PolicyModel& model_;
  std::vector<int64_t> prepared_;
  bool in_place_ = false;
  std::vector<Part> parts_;
  torch::Tensor cond_;
};

}  // namespace

AdaptMode parse_adapt_mode(const std::string& name) {
  if (name == "router") return AdaptMode::kRouter;
  if (name == "router+encoder") return AdaptMode::kRouterEncoder;
  if (name == "new-component") return AdaptMode::kNewComponent;
  if (name == "new-component+encoder") return AdaptMode::kNewComponentEncoder;
  if (name == "full") return AdaptMode::kFull;
  fail(
      "unknown adaptation mode '{}' (expected router, router+encoder, new-component, "
      "new-component+encoder, full)",
      name);
}

bool adds_component(AdaptMode mode) {
  return mode == AdaptMode::kNewComponent || mode == AdaptMode::kNewComponentEncoder;
}

std::string adapt_mode_name(AdaptMode mode) {
  switch (mode) {
    case AdaptMode::kRouter:
      return "router";
    case AdaptMode::kRouterEncoder:
      return "router+encoder";
    case AdaptMode::kNewComponent:
      return "new-component";
    case AdaptMode::kNewComponentEncoder:
      return "new-component+encoder";
    case AdaptMode::kFull:
      return "full";
  }
  return "?";
}

Policy::Policy(std::unique_ptr<State> state) : s_(std::move(state)) {}
Policy::Policy(Policy&&) noexcept = default;
Policy& Policy::operator=(Policy&&) noexcept = default;
Policy::~Policy() = default;

Policy Policy::from_config(const pb::PolicyConfig& config) {
  validate(config);
  if (config.train().seed() != 0) torch::manual_seed(config.train().seed());
  return Policy(std::make_unique<State>(config));
}

const pb::PolicyConfig& Policy::config() const { return s_->config; }
int64_t Policy::num_components() const { return s_->model->num_components(); }
const NoiseSchedule& Policy::schedule() const { return s_->schedule; }
PolicyModel& Policy::inference_model() { return s_->inference(); }
PolicyModel& Policy::trained_model() { return *s_->model; }
int64_t Policy::step() const { return s_->step; }

torch::Tensor Policy::encode(const Observation& obs) {
  torch::NoGradGuard no_grad;
  return s_->inference().encode(obs);
}

torch::Tensor Policy::route(const torch::Tensor& cond) {
  torch::NoGradGuard no_grad;
  return s_->inference().router()->forward(cond);
}

std::unique_ptr<ScoreFunction> Policy::score_function() {
  return std::make_unique<LocalScoreFunction>(s_->inference());
}

ActResult Policy::act(const Observation& obs, uint64_t seed, const ActOptions& options) {
  torch::NoGradGuard no_grad;
  auto& m = s_->inference();
  m.train(false);
  const auto& c = s_->config;
  ActResult r;
  auto cond = m.encode(obs);
  r.router_weights = m.router()->forward(cond);
  auto plan =
      plan_components(r.router_weights, options.top_k, options.mask, m.router()->softmax_mode());
  r.components = plan.components;
  r.weights = torch::zeros_like(r.router_weights)
                  .index_copy(1, torch::tensor(plan.components, torch::kInt64), plan.weights);
  const int64_t steps = options.steps > 0 ? options.steps : c.scheduler().inference_steps();
  const bool ddpm = options.ddpm || c.scheduler().kind() == pb::SchedulerConfig::DDPM;
  SeededNoise noise({seed}, {obs.batch()});
  LocalScoreFunction score(m);
  auto x = sample(s_->schedule, ddpm ? SamplerKind::kDdpm : SamplerKind::kDdim, steps, score, cond,
                  plan, noise, c.horizon(), c.action_dim());
  r.actions = m.normaliser().action.unnormalise(x);
  r.executed = r.actions.narrow(1, c.n_obs_steps() - 1, c.n_action_steps());
  return r;
}

void Policy::fit_normaliser(const torch::Tensor& obs, const torch::Tensor& actions) {
  const auto& nc = s_->config.normaliser();
  const std::vector<int64_t> ignore(nc.ignore_obs().begin(), nc.ignore_obs().end());
  Normaliser n{AffineNormaliser::fit(obs, nc.mode(), "observations", nc.obs_min_range(), ignore),
               AffineNormaliser::fit(actions, nc.mode(), "actions")};
  s_->model->normaliser() = n;
  if (s_->ema) s_->ema->normaliser() = n.clone();
}

namespace {

// The normaliser module of a checkpoint, checked: its four tensors by name, each of the config's
// dimension, finite, and no zero action scale (actions are divided by it). A zero observation
// scale is legal: an ignored dimension.
Normaliser checked_normaliser(const NamedTensors& t, const pb::PolicyConfig& c,
                              const std::string& where) {
  const char* names[] = {"obs.scale", "obs.offset", "action.scale", "action.offset"};
  if (t.size() != 4) fail("{}: expected 4 tensors, got {}", where, t.size());
  for (size_t i = 0; i < 4; ++i) {
    const int64_t dim = i < 2 ? c.obs_dim() : c.action_dim();
    const auto& [name, v] = t[i];
    if (name != names[i]) fail("{}: tensor {} is '{}', expected '{}'", where, i, name, names[i]);
    if (v.dim() != 1 || v.size(0) != dim)
      fail("{}: '{}' has shape [{}], the config's {} dimension is {}", where, name,
           fmt::join(v.sizes(), ", "), i < 2 ? "observation" : "action", dim);
    if (!torch::isfinite(v).all().item<bool>())
      fail("{}: '{}' holds NaN or Inf (at index {})", where, name,
           (~torch::isfinite(v)).nonzero()[0][0].item<int64_t>());
  }
  const auto& action_scale = t[2].second;
  if ((action_scale == 0).any().item<bool>())
    fail("{}: 'action.scale' is 0 at index {} (actions are divided by it)", where,
         (action_scale == 0).nonzero()[0][0].item<int64_t>());
  return {{t[0].second, t[1].second}, {t[2].second, t[3].second}};
}

void check_batch(const TrainBatch& b, const pb::PolicyConfig& c) {
  if (!b.actions.defined() || b.actions.dim() != 3 || b.actions.size(1) != c.horizon() ||
      b.actions.size(2) != c.action_dim()) {
    fail("train batch: expected actions [B, {}, {}], got {}", c.horizon(), c.action_dim(),
         b.actions.defined() ? b.actions.sizes() : at::IntArrayRef{});
  }
  if (!b.obs.low_dim.defined() || b.obs.low_dim.size(0) != b.actions.size(0)) {
    fail("train batch: observations and actions disagree on batch size");
  }
  if (!torch::isfinite(b.actions).all().item<bool>() ||
      !torch::isfinite(b.obs.low_dim).all().item<bool>()) {
    fail("train batch: non-finite values in observations or actions");
  }
}

// Composed-noise MSE of model `m` on a batch, less `specialisation` times the routing
// information of its weights; draws noise and timesteps from `gen`.
torch::Tensor composed_loss(PolicyModel& m, const NoiseSchedule& schedule, const TrainBatch& batch,
                            const pb::PolicyConfig& c, double dropout, double specialisation,
                            torch::Generator& gen) {
  auto cond = m.encode(batch.obs);
  auto router_in = c.router().detach_input() ? cond.detach() : cond;
  auto w = m.router()->forward(router_in);
  const int64_t b = w.size(0), k = w.size(1);
  if (dropout > 0 && k > 1) {
    // Component dropout: mask each with probability p, keep at least one per sample.
    auto keep = torch::rand({b, k}, gen) >= dropout;
    auto none = keep.any(1).logical_not();
    if (none.any().item<bool>()) {
      auto pick = torch::randint(k, {b}, gen, torch::kInt64);
      keep = keep.logical_or(torch::one_hot(pick, k).to(torch::kBool) & none.unsqueeze(1));
    }
    w = w * keep;
    if (m.router()->softmax_mode()) w = w / w.sum(1, true);
  }
  auto a0 = m.normaliser().action.normalise(batch.actions);
  auto noise = torch::randn(a0.sizes(), gen, torch::kFloat32);
  auto t = torch::randint(schedule.train_steps(), {b}, gen, torch::kInt64);
  auto noisy = schedule.add_noise(a0, noise, t);
  auto pred = compose(m.eval_components(noisy, t, cond), w);
  auto loss = torch::mse_loss(pred, noise);
  if (specialisation > 0) loss = loss - specialisation * routing_information(w);
  return loss;
}

}  // namespace

TrainStats Policy::train_step(const TrainBatch& batch) {
  auto& s = *s_;
  if (s.inference_only)
    fail("train_step: this policy was loaded without its training state (LoadOptions)");
  check_batch(batch, s.config);
  if (!s.optimizer) s.rebuild_optimizer();
  if (s.live_tensors.empty()) fail("train_step: every parameter is frozen");
  s.model->train(true);
  s.optimizer->zero_grad();
  auto loss =
      composed_loss(*s.model, s.schedule, batch, s.config, s.config.train().component_dropout(),
                    s.config.train().router_specialisation(), s.gen);
  if (!torch::isfinite(loss).item<bool>())
    fail("train_step {}: loss is {}", s.step, loss.item<double>());
  loss.backward();
  // The schedule and the EMA warm-up follow the optimiser's own step count, which restarts with
  // each adaptation: an adaptation warms up and decays over its own steps, not the base's.
  const double lr_scale = lr_multiplier(s.config.train().optimizer(), s.moments.steps);
  TrainStats st;
  st.grad_norm = s.optimizer->step(lr_scale);
  ++s.step;
  if (s.ema) {
    ema_update(s.ema_tensors, s.live_tensors, ema_decay(s.config.train().ema(), s.moments.steps));
  }
  for (const auto& name : s.model->module_names()) {
    if (!s.module_frozen(name)) s.versions[name] = static_cast<uint64_t>(s.step);
  }
  st.step = s.step;
  st.loss = loss.item<double>();
  st.lr = s.config.train().optimizer().lr() * lr_scale;
  return st;
}

double Policy::eval_loss(const TrainBatch& batch, uint64_t seed) {
  check_batch(batch, s_->config);
  torch::NoGradGuard no_grad;
  auto& m = s_->inference();
  m.train(false);
  auto gen = at::make_generator<at::CPUGeneratorImpl>(seed);
  return composed_loss(m, s_->schedule, batch, s_->config, 0.0, 0.0, gen).item<double>();
}

void Policy::set_training_length(int64_t steps) {
  if (steps < 0) fail("training length {} must be >= 0", steps);
  s_->config.mutable_train()->mutable_optimizer()->set_total_steps(steps);
}

double Policy::action_reach(const torch::Tensor& actions) const {
  const auto& s = *s_;
  if (actions.dim() != 2 || actions.size(1) != s.config.action_dim()) {
    fail("action_reach: expected actions [N, {}], got {}", s.config.action_dim(), actions.sizes());
  }
  if (actions.numel() == 0) return 0.0;
  const double reach =
      s.model->normaliser().action.normalise(actions.to(torch::kFloat)).abs().max().item<double>();
  if (!std::isfinite(reach)) fail("action_reach: non-finite actions");
  return reach;
}

double Policy::cover_actions(const torch::Tensor& actions) {
  auto& s = *s_;
  auto* scheduler = s.config.mutable_scheduler();
  const double reach = action_reach(actions);
  if (!scheduler->clip_sample()) return scheduler->clip_range();
  if (reach > scheduler->clip_range()) {
    log::get("policy")->warn(
        "actions reach {:.3f} in the normaliser's units, beyond the sampler's clip {:.3f}: the "
        "clip widens to cover them (the normaliser stays)",
        reach, scheduler->clip_range());
    scheduler->set_clip_range(reach);
    s.schedule = NoiseSchedule(*scheduler);
  }
  return scheduler->clip_range();
}

int64_t Policy::optimizer_steps() const { return s_->moments.steps; }

void Policy::set_component_frozen(int64_t component, bool frozen) {
  s_->model->slot(component);  // validates the index
  s_->frozen[component] = frozen;
  s_->optimizer.reset();  // rebuilt with the new masks (same moments) at the next step
}

bool Policy::component_frozen(int64_t component) const {
  s_->model->slot(component);
  return s_->frozen[component];
}

ParameterReport Policy::parameter_report() const {
  ParameterReport r;
  r.total = s_->model->parameter_count();
  for (const auto& t : s_->trainable(*s_->model)) {
    if (!t.row_mask.defined()) {
      r.trainable += t.param.numel();
    } else {
      r.trainable += t.param.numel() / t.param.size(0) * t.row_mask.sum().item<int64_t>();
    }
  }
  return r;
}

namespace {
// `config` plus one component per entry of `sources`, each with that component's architecture.
pb::PolicyConfig grown_config(const pb::PolicyConfig& config, const std::vector<int64_t>& sources) {
  pb::PolicyConfig grown = config;
  for (auto src : sources) *grown.add_components() = config.components(src);
  return grown;
}
// A model for `grown` holding every module of `old` but the router, and its normaliser.
std::unique_ptr<PolicyModel> with_old_modules(const PolicyModel& old,
                                              const pb::PolicyConfig& grown) {
  auto m = std::make_unique<PolicyModel>(grown);
  for (const auto& name : old.module_names()) {
    if (name != "router") m->load_module(name, old.module_parameters(name), name);
  }
  m->normaliser() = old.normaliser();
  return m;
}

// `old` in a model for `grown`, whose task table has more rows: old rows copied, new rows the
// mean of the old ones (a neutral start: no task is favoured).
std::unique_ptr<PolicyModel> with_more_tasks(const PolicyModel& old,
                                             const pb::PolicyConfig& grown) {
  torch::NoGradGuard no_grad;
  auto m = std::make_unique<PolicyModel>(grown);
  const int64_t rows = grown.encoder().low_dim().num_tasks();
  for (const auto& name : old.module_names()) {
    auto params = old.module_parameters(name);
    if (name == "encoder") {
      for (auto& [pname, t] : params) {
        if (pname != "task_embedding.weight") continue;
        auto extra = t.mean(0, true).expand({rows - t.size(0), t.size(1)});
        t = torch::cat({t, extra}, 0);
      }
    }
    m->load_module(name, params, "adapt: grown task table");
  }
  m->normaliser() = old.normaliser();
  return m;
}
}  // namespace

void Policy::prepare_new_tasks(const std::vector<int64_t>& ids) {
  auto& s = *s_;
  s.new_task_rows.clear();
  if (ids.empty()) return;
  const int64_t rows = s.config.encoder().low_dim().num_tasks();
  if (rows <= 0) {
    fail(
        "adapt: new task ids {} but the base policy has no task embedding (num_tasks 0): it "
        "can't tell tasks apart",
        fmt::join(ids, ", "));
  }
  const int64_t top = *std::max_element(ids.begin(), ids.end());
  if (*std::min_element(ids.begin(), ids.end()) < 0)
    fail("adapt: negative task id in {}", fmt::join(ids, ", "));
  if (top >= rows) {
    pb::PolicyConfig grown = s.config;
    grown.mutable_encoder()->mutable_low_dim()->set_num_tasks(static_cast<int32_t>(top + 1));
    auto model = with_more_tasks(*s.model, grown);
    std::unique_ptr<PolicyModel> ema;
    if (s.ema) {
      ema = with_more_tasks(*s.ema, grown);
      ema->train(false);
    }
    log::get("policy")->info("adapt: task table grows from {} to {} rows for task {}", rows,
                             top + 1, top);
    s.config = grown;
    s.model = std::move(model);
    s.ema = std::move(ema);
  }
  s.new_task_rows = ids;
}

ParameterReport Policy::adapt(AdaptMode mode, const AdaptOptions& options) {
  auto& s = *s_;
  prepare_new_tasks(options.new_tasks);
  const int64_t k = num_components();
  if (adds_component(mode)) {
    if (options.source < 0 || options.source >= k) {
      fail("adapt new-component: source component {} does not exist (policy has {})",
           options.source, k);
    }
    const auto grown = grown_config(s.config, {options.source});
    // Built once from the trained weights and once from the EMA weights, with the same noise,
    // so the old components keep both their trained and their inference weights exactly.
    auto build = [&](PolicyModel& old) {
      auto gen = at::make_generator<at::CPUGeneratorImpl>(options.seed);
      auto m = with_old_modules(old, grown);
      m->set_router(Router(old.router()->grown(options.noise, gen)));
      // Upcycled new component: mean of same-architecture components (+ noise) or a copy.
      auto src = old.slot(options.source);
      const auto& group = old.groups()[src.group];
      torch::NoGradGuard no_grad;
      auto fresh = m->module_parameters(component_module(k));
      auto base = group.stack->row_parameters(src.row);
      for (size_t i = 0; i < fresh.size(); ++i) {
        torch::Tensor v;
        if (options.copy_source) {
          v = base[i].second.clone();
        } else {
          v = group.stack->named_parameters()[base[i].first].mean(0);
          v = v + torch::rand(v.sizes(), gen) * options.noise;
        }
        fresh[i].second.copy_(v);
      }
      return m;
    };
    auto model = build(*s.model);
    std::unique_ptr<PolicyModel> ema;
    if (s.ema) {
      ema = build(*s.ema);
      ema->train(false);
    }
    s.config = grown;
    s.model = std::move(model);
    s.ema = std::move(ema);
    s.frozen.push_back(false);
  }
  const bool freeze_components = mode != AdaptMode::kFull;
  for (int64_t i = 0; i < static_cast<int64_t>(s.frozen.size()); ++i) {
    s.frozen[i] = freeze_components && !(adds_component(mode) && i == k);
  }
  s.encoder_frozen = mode == AdaptMode::kRouter || mode == AdaptMode::kNewComponent;
  s.router_frozen = false;
  s.optimizer.reset();
  s.moments = {};  // adaptation starts a fresh optimiser
  s.rebuild_optimizer();
  auto report = parameter_report();
  log::get("policy")->info("adapt {}: {} of {} parameters trainable ({:.2f}%)",
                           adapt_mode_name(mode), report.trainable, report.total,
                           100.0 * report.fraction());
  return report;
}

void Policy::grow_served(const std::vector<int64_t>& sources, const NamedTensors& router,
                         const std::string& origin) {
  auto& s = *s_;
  const int64_t k = num_components();
  for (auto src : sources) {
    if (src < 0 || src >= k) {
      fail("{}: source component {} does not exist (policy has {})", origin, src, k);
    }
  }
  const auto grown = grown_config(s.config, sources);
  auto build = [&](const PolicyModel& old) {
    auto m = with_old_modules(old, grown);
    m->load_module("router", router, origin);  // checks every shape before it copies
    for (size_t j = 0; j < sources.size(); ++j) {
      const auto src = sources[j];
      m->load_module(component_module(k + static_cast<int64_t>(j)),
                     old.module_parameters(component_module(src)), origin);
    }
    m->train(false);
    return m;
  };
  // Both built before either is installed: a bad router leaves the policy as it was.
  auto model = build(*s.model);
  std::unique_ptr<PolicyModel> ema = s.ema ? build(*s.ema) : nullptr;
  s.config = grown;
  s.model = std::move(model);
  s.ema = std::move(ema);
  s.frozen.resize(grown.components_size(), true);
  s.optimizer.reset();
  s.moments = {};
  s.rebuild_optimizer();
}

const std::vector<pb::DemoProvenance>& Policy::training_demos() const { return s_->training_demos; }

void Policy::add_training_demos(const std::vector<pb::DemoProvenance>& demos) {
  for (const auto& d : demos) {
    auto same = [&](const pb::DemoProvenance& e) {
      return e.task() == d.task() && e.dataset() == d.dataset();
    };
    auto it = std::find_if(s_->training_demos.begin(), s_->training_demos.end(), same);
    if (it == s_->training_demos.end()) {
      s_->training_demos.push_back(d);
    } else {
      std::set<uint64_t> seeds(it->seeds().begin(), it->seeds().end());
      seeds.insert(d.seeds().begin(), d.seeds().end());
      it->clear_seeds();
      for (auto v : seeds) it->add_seeds(v);
    }
  }
}

std::vector<std::string> Policy::module_names() const { return s_->model->module_names(); }

checkpoint::Module Policy::inference_module(const std::string& name) const {
  auto& s = *s_;
  const auto names = module_names();
  if (std::find(names.begin(), names.end(), name) == names.end())
    fail("no module '{}' (modules: {})", name, fmt::join(names, ", "));
  return s.module(name, s.ema ? *s.ema : *s.model);
}

void Policy::save(const std::string& path) const {
  auto& s = *s_;
  pb::CheckpointHeader header;
  *header.mutable_config() = s.config;
  header.set_param_version(static_cast<uint64_t>(s.step));
  header.set_train_step(s.step);
  for (const auto& d : s.training_demos) *header.add_training_demos() = d;
  std::vector<checkpoint::Module> modules;
  auto& inf = s.ema ? *s.ema : *s.model;
  auto add = [&](const std::string& name, PolicyModel& m, const std::string& stored) {
    modules.push_back(s.module(name, m));
    modules.back().name = stored;
  };
  for (const auto& name : inf.module_names()) add(name, inf, name);
  const auto& n = inf.normaliser();
  modules.push_back({"normaliser",
                     0,
                     0,
                     true,
                     {{"obs.scale", n.obs.scale},
                      {"obs.offset", n.obs.offset},
                      {"action.scale", n.action.scale},
                      {"action.offset", n.action.offset}}});
  // Raw (non-EMA) weights, AdamW moments and the training noise generator: what resuming
  // needs to continue exactly as if never stopped.
  if (s.ema) {
    for (const auto& name : s.model->module_names()) add(name, *s.model, "train/" + name);
  }
  checkpoint::Module adam{"optimizer", 0, static_cast<uint64_t>(s.moments.steps), false, {}};
  for (const auto& [name, mv] : s.moments.mv) {
    adam.tensors.emplace_back("m/" + name, mv.first);
    adam.tensors.emplace_back("v/" + name, mv.second);
  }
  modules.push_back(std::move(adam));
  modules.push_back({"rng", 0, 0, false, {{"train_noise", s.gen.get_state().to(torch::kFloat32)}}});
  checkpoint::write(path, header, modules);
}

Policy Policy::load(const std::string& path, const LoadOptions& options) {
  const auto training_module = [](const std::string& name) {
    return name.rfind("train/", 0) == 0 || name == "optimizer" || name == "rng";
  };
  auto contents = checkpoint::read(path, [&](const std::string& name) {
    return options.training_state || !training_module(name);
  });
  const auto& config = contents.header.config();
  try {
    validate(config);
  } catch (const InputError& e) {
    fail("checkpoint {}: {}", path, e.what());
  }
  auto state = std::make_unique<State>(config);
  auto load_into = [&](PolicyModel& m, const std::string& prefix) {
    for (const auto& name : m.module_names()) {
      auto it = contents.modules.find(prefix + name);
      if (it == contents.modules.end())
        fail("checkpoint {}: module '{}' missing", path, prefix + name);
      const auto& mod = it->second;
      const int64_t c = component_of_module(name);
      if (c >= 0) {
        const uint64_t want = architecture_hash(config.components(c), m.shape());
        if (mod.arch_hash != want) {
          fail(
              "checkpoint {}, module '{}': arch hash {:016x} does not match the config's {} "
              "({:016x})",
              path, mod.name, mod.arch_hash, architecture_name(config.components(c)), want);
        }
        state->frozen[c] = mod.frozen;
      }
      if (name == "encoder") state->encoder_frozen = mod.frozen;
      if (name == "router") state->router_frozen = mod.frozen;
      state->versions[name] = mod.param_version;
      m.load_module(name, mod.tensors, fmt::format("checkpoint {}, module '{}'", path, mod.name));
    }
    m.normaliser() = checked_normaliser(contents.at("normaliser").tensors, config,
                                        fmt::format("checkpoint {}, module 'normaliser'", path));
  };
  if (!contents.modules.count("normaliser"))
    fail("checkpoint {}: module 'normaliser' missing", path);
  if (state->ema) {
    load_into(*state->ema, "");
    if (contents.modules.count("train/router")) {
      load_into(*state->model, "train/");
    } else {
      state->model->copy_from(*state->ema);
    }
  } else {
    load_into(*state->model, "");
  }
  state->step = contents.header.train_step();
  state->training_demos.assign(contents.header.training_demos().begin(),
                               contents.header.training_demos().end());
  state->inference_only = !options.training_state;
  // Older checkpoints have neither: training then resumes with fresh moments and noise.
  if (options.training_state && !contents.modules.count("optimizer") && state->step > 0) {
    log::get("policy")->warn(
        "checkpoint {}: no optimiser state; training from it restarts AdamW and the LR schedule",
        path);
  }
  if (auto it = contents.modules.find("optimizer"); it != contents.modules.end()) {
    state->moments.steps = static_cast<int64_t>(it->second.param_version);
    for (const auto& [name, t] : it->second.tensors) {
      const bool m = name.rfind("m/", 0) == 0, v = name.rfind("v/", 0) == 0;
      if (!m && !v) fail("checkpoint {}, module 'optimizer': unexpected tensor '{}'", path, name);
      auto& e = state->moments.mv[name.substr(2)];
      (m ? e.first : e.second) = t;
    }
    for (const auto& [name, e] : state->moments.mv) {
      if (!e.first.defined() || !e.second.defined() || !e.first.sizes().equals(e.second.sizes()))
        fail("checkpoint {}, module 'optimizer': moments of '{}' incomplete", path, name);
    }
  }
  if (auto it = contents.modules.find("rng"); it != contents.modules.end()) {
    const auto& t = it->second.tensors;
    if (t.size() != 1 || t[0].first != "train_noise")
      fail("checkpoint {}, module 'rng': expected one tensor 'train_noise'", path);
    try {
      state->gen.set_state(t[0].second.to(torch::kUInt8));
    } catch (const std::exception& e) {
      fail("checkpoint {}, module 'rng': {}", path, e.what());
    }
  }
  return Policy(std::move(state));
}

}  // namespace fdp::policy
