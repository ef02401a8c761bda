#include "learner/dataset_batches.h"

#include <algorithm>
#include <cctype>

#include <sstream>

#include "common/error.h"

namespace fdp::learner {

data::SamplerConfig sampler_config(const pb::PolicyConfig& config, const std::string& split) {
  data::SamplerConfig s;
  s.horizon = config.horizon();
  s.n_obs_steps = config.n_obs_steps();
  s.n_action_steps = config.n_action_steps();
  s.split = split;
  if (config.encoder().has_image()) s.image_key = config.encoder().image().key();
  return s;
}

int max_task_id(const data::SequenceSampler& sampler) {
  int out = 0;
  for (size_t i = 0; i < sampler.size(); i += std::max<size_t>(1, sampler.size() / 4096)) {
    out = std::max(out, sampler.get(i).task_id);
  }
  return out;
}

std::vector<std::string> split_files(const std::string& list) {
  std::vector<std::string> out;
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  if (out.empty()) fail("no dataset files in '{}'", list);
  return out;
}

DatasetSpecs parse_dataset_specs(const std::vector<std::string>& specs) {
  DatasetSpecs out;
  for (const auto& spec : specs) {
    const auto colon = spec.rfind(':');
    const std::string tail = colon == std::string::npos ? "" : spec.substr(colon + 1);
    const bool limited = !tail.empty() && std::all_of(tail.begin(), tail.end(), ::isdigit);
    if (!limited) {
      out.paths.push_back(spec);
      continue;
    }
    const std::string path = spec.substr(0, colon);
    const int n = std::stoi(tail);
    if (path.empty() || n < 1) fail("dataset '{}': expected PATH or PATH:N with N >= 1", spec);
    out.paths.push_back(path);
    out.max_demos[path] = n;
  }
  return out;
}

DatasetBatches::DatasetBatches(const std::vector<std::string>& files,
                               const pb::PolicyConfig& config, const std::string& split) {
  auto specs = parse_dataset_specs(files);
  auto sc = sampler_config(config, split);
  sc.max_demos = specs.max_demos;
  sampler_ = std::make_unique<data::SequenceSampler>(specs.paths, sc);
  if (sampler_->size() == 0) fail("datasets {} have no '{}' windows", fmt::join(files, ","), split);
  if (config.obs_dim() != sampler_->obs_dim() || config.action_dim() != sampler_->action_dim()) {
    fail("datasets {}: obs dim {} / action dim {}, but the policy config expects {} / {}",
         fmt::join(files, ","), sampler_->obs_dim(), sampler_->action_dim(), config.obs_dim(),
         config.action_dim());
  }
  task_ids_ = config.encoder().low_dim().num_tasks() > 0;
  if (config.encoder().has_image()) {
    const auto& im = config.encoder().image();
    if (sampler_->image_height() != im.height() || sampler_->image_width() != im.width()) {
      fail("datasets {}: obs/{} frames are {}x{}, the policy config expects {}x{}",
           fmt::join(files, ","), im.key(), sampler_->image_width(), sampler_->image_height(),
           im.width(), im.height());
    }
    if (im.crop_height() < 1 || im.crop_height() > im.height() || im.crop_width() < 1 ||
        im.crop_width() > im.width()) {
      fail("policy config: image crop {}x{} must be within the frame {}x{}", im.crop_width(),
           im.crop_height(), im.width(), im.height());
    }
    images_ = true;
    crop_h_ = im.crop_height();
    crop_w_ = im.crop_width();
  }
}

policy::TrainBatch DatasetBatches::gather(const std::vector<size_t>& indices) const {
  return assemble(indices, images_ ? Frames::kWhole : Frames::kNone);
}

policy::TrainBatch DatasetBatches::assemble(const std::vector<size_t>& indices, Frames mode,
                                            torch::Generator* gen) const {
  const bool images = images_ && mode != Frames::kNone;
  const int64_t n = static_cast<int64_t>(indices.size());
  const int64_t to = sampler_->config().n_obs_steps, h = sampler_->config().horizon;
  auto obs = torch::empty({n, to, obs_dim()});
  auto act = torch::empty({n, h, action_dim()});
  auto task = torch::empty({n}, torch::kInt64);
  const int64_t ih = sampler_->image_height(), iw = sampler_->image_width();
  torch::Tensor frames;  // [n, To, H, W, 3] as stored
  if (images) frames = torch::empty({n, to, ih, iw, 3}, torch::kUInt8);
  for (int64_t i = 0; i < n; ++i) {
    auto w = sampler_->get(indices[i]);
    std::copy(w.obs.begin(), w.obs.end(), obs[i].data_ptr<float>());
    std::copy(w.actions.begin(), w.actions.end(), act[i].data_ptr<float>());
    if (images) std::copy(w.images.begin(), w.images.end(), frames[i].data_ptr<uint8_t>());
    task[i] = w.task_id;
  }
  policy::TrainBatch b;
  if (images) {
    auto chw = frames.permute({0, 1, 4, 2, 3});  // [n, To, 3, H, W]
    if (mode == Frames::kRandomCrop) {
      auto ys = torch::randint(ih - crop_h_ + 1, {n, to}, *gen, torch::kInt64);
      auto xs = torch::randint(iw - crop_w_ + 1, {n, to}, *gen, torch::kInt64);
      const auto y = ys.accessor<int64_t, 2>(), x = xs.accessor<int64_t, 2>();
      auto out = torch::empty({n, to, 3, crop_h_, crop_w_}, torch::kUInt8);
      for (int64_t i = 0; i < n; ++i) {
        for (int64_t t = 0; t < to; ++t) {
          out[i][t].copy_(chw[i][t].narrow(1, y[i][t], crop_h_).narrow(2, x[i][t], crop_w_));
        }
      }
      b.obs.image = out;
    } else {
      b.obs.image = chw.contiguous();  // whole frames: the encoder centre-crops
    }
  }
  b.obs.low_dim = obs;
  if (task_ids_) b.obs.task_id = task;
  b.actions = act;
  return b;
}

policy::TrainBatch DatasetBatches::sample(int64_t n, torch::Generator& gen) const {
  auto idx = torch::randint(static_cast<int64_t>(size()), {n}, gen, torch::kInt64);
  std::vector<size_t> indices(idx.data_ptr<int64_t>(), idx.data_ptr<int64_t>() + n);
  return assemble(indices, images_ ? Frames::kRandomCrop : Frames::kNone, &gen);
}

policy::TrainBatch DatasetBatches::range(size_t begin, size_t n) const {
  std::vector<size_t> indices;
  for (size_t i = begin; i < std::min(size(), begin + n); ++i) indices.push_back(i);
  return gather(indices);
}

std::pair<torch::Tensor, torch::Tensor> DatasetBatches::normaliser_samples(
    size_t max_windows) const {
  const size_t stride = std::max<size_t>(1, size() / max_windows);
  std::vector<size_t> indices;
  for (size_t i = 0; i < size(); i += stride) indices.push_back(i);
  auto b = assemble(indices, Frames::kNone);  // the normaliser is low-dim only
  return {b.obs.low_dim.flatten(0, 1), b.actions.flatten(0, 1)};
}

}  // namespace fdp::learner
