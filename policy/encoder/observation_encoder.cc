#include "policy/encoder/observation_encoder.h"

#include "common/error.h"
#include "policy/format.h"
#include "policy/nn/stacked_layers.h"

namespace fdp::policy {

ObservationEncoderImpl::ObservationEncoderImpl(const pb::EncoderConfig& config, int64_t obs_dim,
                                               int64_t n_obs_steps)
    : config_(config), obs_dim_(obs_dim), n_obs_steps_(n_obs_steps) {
  namespace tnn = torch::nn;
  step_dim_ = obs_dim;
  const auto& ld = config.low_dim();
  if (ld.hidden_size() > 0) {
    state_mlp_ = tnn::Sequential();
    int64_t in = obs_dim;
    for (int i = 0; i < ld.hidden_size(); ++i) {
      state_mlp_->push_back(tnn::Linear(in, ld.hidden(i)));
      if (i + 1 < ld.hidden_size()) state_mlp_->push_back(tnn::Mish());
      in = ld.hidden(i);
    }
    register_module("state_mlp", state_mlp_);
    step_dim_ = in;
  }
  if (config.has_image()) {
    const auto& im = config.image();
    std::vector<int64_t> chans(im.conv_channels().begin(), im.conv_channels().end());
    if (chans.empty()) chans = {32, 64, 64};
    if (im.conv_strides_size() > 0 && im.conv_strides_size() != static_cast<int>(chans.size()))
      fail("image encoder: {} conv strides for {} conv layers", im.conv_strides_size(),
           chans.size());
    cnn_ = tnn::Sequential();
    int64_t in = 3;
    for (size_t i = 0; i < chans.size(); ++i) {
      const int64_t stride = im.conv_strides_size() > 0 ? im.conv_strides(i) : (i == 0 ? 2 : 1);
      if (stride < 1 || stride > 4 || chans[i] < 1)
        fail("image encoder: conv layer {}: {} channels, stride {}", i, chans[i], stride);
      cnn_->push_back(tnn::Conv2d(tnn::Conv2dOptions(in, chans[i], 3).stride(stride).padding(1)));
      cnn_->push_back(
          tnn::GroupNorm(tnn::GroupNormOptions(std::min<int64_t>(8, chans[i]), chans[i])));
      cnn_->push_back(tnn::ReLU());
      in = chans[i];
    }
    register_module("cnn", cnn_);
    keypoints_ =
        register_module("keypoints", tnn::Conv2d(tnn::Conv2dOptions(in, im.keypoints(), 1)));
    image_out_ = register_module("image_out", tnn::Linear(2 * im.keypoints(), im.feature_dim()));
    step_dim_ += im.feature_dim();
  }
  output_dim_ = step_dim_ * n_obs_steps;
  if (ld.num_tasks() > 0) {
    task_embedding_ =
        register_module("task_embedding", tnn::Embedding(ld.num_tasks(), ld.task_embed_dim()));
    output_dim_ += ld.task_embed_dim();
  }
}

torch::Tensor ObservationEncoderImpl::encode_images(const torch::Tensor& image) {
  const auto& im = config_.image();
  const int64_t ch = im.crop_height(), cw = im.crop_width();
  // Whole frames are centre-cropped; frames of the crop size are taken as they are (training
  // batches, randomly cropped by the data pipeline from the training generator, so a resumed
  // run draws the same crops).
  const bool whole =
      image.dim() == 5 && image.size(3) == im.height() && image.size(4) == im.width();
  const bool cropped = image.dim() == 5 && image.size(3) == ch && image.size(4) == cw;
  if (image.dim() != 5 || image.size(1) != n_obs_steps_ || image.size(2) != 3 ||
      !(whole || cropped)) {
    fail("image observation: expected [B, {}, 3, {}, {}] (or the crop, {}x{}), got {}",
         n_obs_steps_, im.height(), im.width(), ch, cw, image.sizes());
  }
  const int64_t b = image.size(0), to = image.size(1);
  auto x = image.flatten(0, 1);
  x = x.scalar_type() == torch::kUInt8 ? x.to(torch::kFloat32) / 255.0 : x.to(torch::kFloat32);
  if (!cropped) x = x.narrow(2, (im.height() - ch) / 2, ch).narrow(3, (im.width() - cw) / 2, cw);
  auto feat = keypoints_(cnn_->forward(x));  // [N, P, h, w]
  const int64_t n = feat.size(0), p = feat.size(1), h = feat.size(2), w = feat.size(3);
  auto attn = torch::softmax(feat.view({n, p, h * w}), -1);
  auto ys = torch::linspace(-1, 1, h).view({h, 1}).expand({h, w}).reshape({1, 1, h * w});
  auto xs = torch::linspace(-1, 1, w).view({1, w}).expand({h, w}).reshape({1, 1, h * w});
  auto kp = torch::cat({(attn * xs).sum(-1), (attn * ys).sum(-1)}, -1);  // [N, 2P]
  return image_out_(kp).view({b, to, -1});
}

torch::Tensor ObservationEncoderImpl::forward(const torch::Tensor& low_dim,
                                              const torch::Tensor& image,
                                              const torch::Tensor& task_id) {
  if (low_dim.dim() != 3 || low_dim.size(1) != n_obs_steps_ || low_dim.size(2) != obs_dim_) {
    fail("observation: expected low_dim [B, {}, {}], got {}", n_obs_steps_, obs_dim_,
         low_dim.sizes());
  }
  auto x = state_mlp_ ? state_mlp_->forward(low_dim) : low_dim;
  if (cnn_) {
    if (!image.defined()) fail("observation: this policy needs images, none given");
    x = torch::cat({x, encode_images(image)}, -1);
  }
  auto c = x.flatten(1);
  if (task_embedding_) {
    if (!task_id.defined()) fail("observation: this policy needs a task id, none given");
    const auto n = config_.low_dim().num_tasks();
    if (task_id.numel() > 0 &&
        (task_id.min().item<int64_t>() < 0 || task_id.max().item<int64_t>() >= n)) {
      fail("observation: task id out of range [0, {}): got {}..{}", n,
           task_id.min().item<int64_t>(), task_id.max().item<int64_t>());
    }
    c = torch::cat({c, task_embedding_(task_id)}, -1);
  }
  return c;
}

}  // namespace fdp::policy
