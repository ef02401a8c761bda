#include "policy/train/optimizer.h"

#include <cmath>

namespace fdp::policy {

torch::Tensor expand_row_mask(const torch::Tensor& mask, int64_t rank) {
  std::vector<int64_t> shape(rank, 1);
  shape[0] = mask.size(0);
  return mask.view(shape);
}

MaskedAdamW::MaskedAdamW(std::vector<TrainableTensor> tensors, const pb::OptimizerConfig& config,
                         AdamMoments& moments)
    : tensors_(std::move(tensors)), config_(config), moments_(moments) {
  for (auto& t : tensors_) {
    auto& e = moments_.mv[t.name];
    if (!e.first.defined() || !e.first.sizes().equals(t.param.sizes())) {
      e = {torch::zeros_like(t.param).detach(), torch::zeros_like(t.param).detach()};
    }
    mv_.push_back(&e);
  }
}

void MaskedAdamW::zero_grad() {
  for (auto& t : tensors_) {
    if (t.param.grad().defined()) t.param.mutable_grad().zero_();
  }
}

double MaskedAdamW::step(double lr_scale) {
  torch::NoGradGuard no_grad;
  const int64_t steps = ++moments_.steps;
  double sq = 0;
  for (auto& t : tensors_) {
    auto g = t.param.grad();
    if (!g.defined()) continue;
    if (t.row_mask.defined()) g.mul_(expand_row_mask(t.row_mask, g.dim()));
    sq += g.pow(2).sum().item<double>();
  }
  const double norm = std::sqrt(sq);
  const double clip = config_.grad_clip() > 0 && norm > config_.grad_clip()
                          ? config_.grad_clip() / (norm + 1e-6)
                          : 1.0;
  const double b1 = config_.beta1(), b2 = config_.beta2();
  const double c1 = 1 - std::pow(b1, double(steps)), c2 = 1 - std::pow(b2, double(steps));
  for (size_t i = 0; i < tensors_.size(); ++i) {
    auto& t = tensors_[i];
    auto g = t.param.grad();
    if (!g.defined()) continue;
    if (clip != 1.0) g = g * clip;
    const double lr = (t.encoder ? config_.encoder_lr() : config_.lr()) * lr_scale;
    auto& [m0, v0] = *mv_[i];
    auto m = m0 * b1 + g * (1 - b1);
    auto v = v0 * b2 + g * g * (1 - b2);
    auto updated = t.param * (1 - lr * config_.weight_decay()) -
                   (lr / c1) * m / ((v / c2).sqrt() + config_.eps());
    if (t.row_mask.defined()) {
      auto keep = expand_row_mask(t.row_mask, t.param.dim());
      t.param.copy_(torch::where(keep, updated, t.param));
      m0 = torch::where(keep, m, m0);
      v0 = torch::where(keep, v, v0);
    } else {
      t.param.copy_(updated);
      m0 = m;
      v0 = v;
    }
  }
  return norm;
}

double lr_multiplier(const pb::OptimizerConfig& config, int64_t step) {
  const int64_t warm = config.warmup_steps();
  if (warm > 0 && step < warm) return double(step + 1) / double(warm);
  const int64_t total = config.total_steps();
  if (total <= 0) return 1.0;
  const double progress =
      std::min(1.0, double(step - warm) / double(std::max<int64_t>(1, total - warm)));
  return 0.5 * (1 + std::cos(M_PI * progress));
}

double ema_decay(const pb::EmaConfig& config, int64_t step) {
  const double s = double(step - 1);
  if (s <= 0) return 0.0;
  const double value = 1 - std::pow(1 + s / config.inv_gamma(), -config.power());
  return std::clamp(value, 0.0, config.max_decay());
}

void ema_update(const std::vector<TrainableTensor>& ema, const std::vector<TrainableTensor>& live,
                double decay) {
  torch::NoGradGuard no_grad;
  for (size_t i = 0; i < ema.size(); ++i) {
    auto updated = ema[i].param * decay + live[i].param * (1 - decay);
    if (live[i].row_mask.defined()) {
      ema[i].param.copy_(
          torch::where(expand_row_mask(live[i].row_mask, updated.dim()), updated, ema[i].param));
    } else {
      ema[i].param.copy_(updated);
    }
  }
}

}  // namespace fdp::policy
