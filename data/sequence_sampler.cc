#include "data/sequence_sampler.h"

#include <algorithm>

#include "common/error.h"
#include "common/log.h"
#include "data/dataset.h"

namespace fdp::data {

SequenceSampler::SequenceSampler(const std::vector<std::string>& files, SamplerConfig config)
    : cfg_(std::move(config)) {
  if (cfg_.horizon < 1 || cfg_.n_obs_steps < 1 || cfg_.n_action_steps < 1)
    fail("sequence sampler: horizon {}, n_obs_steps {}, n_action_steps {} must all be >= 1",
         cfg_.horizon, cfg_.n_obs_steps, cfg_.n_action_steps);
  if (cfg_.n_obs_steps > cfg_.horizon)
    fail("sequence sampler: n_obs_steps {} exceeds horizon {}", cfg_.n_obs_steps, cfg_.horizon);
  if (cfg_.obs_keys.empty()) fail("sequence sampler: no observation keys");
  if (files.empty()) fail("sequence sampler: no dataset files");
  for (const auto& path : files) {
    auto owned = std::make_unique<DatasetReader>(path);
    DatasetReader& r = *owned;
    std::vector<std::string> demos = cfg_.split.empty() ? r.demos() : r.mask(cfg_.split);
    if (auto limit = cfg_.max_demos.find(path); limit != cfg_.max_demos.end()) {
      if (limit->second < 1)
        fail("sequence sampler: {}: demo limit {} must be >= 1", path, limit->second);
      if (demos.size() > static_cast<size_t>(limit->second)) demos.resize(limit->second);
    }
    for (const auto& name : demos) {
      Demo d = r.read(name, cfg_.obs_keys);
      const std::string where = path + ", group data/" + name;
      Episode ep;
      ep.length = static_cast<int>(d.num_samples());
      ep.task_id = cfg_.task_id >= 0 ? cfg_.task_id : std::max(d.task_id, 0);
      ep.file = static_cast<int>(readers_.size());
      ep.demo = name;
      if (!cfg_.image_key.empty()) check_images(r.info(name), where);
      int od = 0;
      for (const auto& kv : d.obs) {
        if (kv.second.dtype == Array::Dtype::kUint8)
          fail(
              "sequence sampler: {}: obs/{} is an image (uint8): name it as the image key, not "
              "among the low-dim keys",
              where, kv.first);
        od += static_cast<int>(kv.second.row_size());
      }
      const int ad = static_cast<int>(d.actions.row_size());
      if (obs_dim_ == 0) obs_dim_ = od, action_dim_ = ad;
      if (od != obs_dim_ || ad != action_dim_)
        fail("sequence sampler: {}: obs dim {} / action dim {} differ from earlier demos' {} / {}",
             where, od, ad, obs_dim_, action_dim_);
      ep.obs.resize(static_cast<size_t>(ep.length) * od);
      for (int t = 0; t < ep.length; ++t) {
        float* row = ep.obs.data() + static_cast<size_t>(t) * od;
        for (const auto& kv : d.obs) {
          const size_t rs = kv.second.row_size();
          const double* src = kv.second.f.data() + t * rs;
          for (size_t k = 0; k < rs; ++k) *row++ = static_cast<float>(src[k]);
        }
      }
      ep.actions.assign(d.actions.f.begin(), d.actions.f.end());
      const int e = static_cast<int>(episodes_.size());
      const int min_start = -(cfg_.n_obs_steps - 1);
      const int max_start = ep.length - cfg_.horizon + (cfg_.n_action_steps - 1);
      for (int s = min_start; s <= max_start; ++s) index_.push_back({e, s});
      episodes_.push_back(std::move(ep));
    }
    if (!cfg_.image_key.empty()) readers_.push_back(std::move(owned));
  }
  fdp::log::get("data")->info(
      "sequence sampler: {} windows from {} episodes (obs dim {}, action dim {}{})", index_.size(),
      episodes_.size(), obs_dim_, action_dim_,
      cfg_.image_key.empty()
          ? ""
          : fmt::format(", images {} {}x{}", cfg_.image_key, image_w_, image_h_));
}

SequenceSampler::~SequenceSampler() = default;

void SequenceSampler::check_images(const DemoInfo& info, const std::string& where) {
  auto it = info.obs_shapes.find(cfg_.image_key);
  if (it == info.obs_shapes.end())
    fail("sequence sampler: {}: no obs/{} (the image key); collect with --images", where,
         cfg_.image_key);
  const auto& shape = it->second;
  if (shape.size() != 4 || shape[3] != 3 || shape[1] == 0 || shape[2] == 0 || shape[1] > 4096 ||
      shape[2] > 4096)
    fail("sequence sampler: {}: obs/{} has shape [{}]; expected RGB frames [T, H, W, 3]", where,
         cfg_.image_key, fmt::join(shape, ", "));
  const int h = static_cast<int>(shape[1]), w = static_cast<int>(shape[2]);
  if (image_h_ == 0) {
    image_h_ = h, image_w_ = w;
    frame_bytes_ = size_t(h) * w * 3;
  } else if (h != image_h_ || w != image_w_) {
    fail("sequence sampler: {}: obs/{} frames are {}x{}, earlier demos' {}x{}", where,
         cfg_.image_key, w, h, image_w_, image_h_);
  }
}

uint64_t SequenceSampler::frames_read() const {
  std::lock_guard<std::mutex> lock(image_mutex_);
  return frames_read_;
}

const std::vector<uint8_t>& SequenceSampler::frame(int episode, int t) const {
  // Called with image_mutex_ held.
  const uint64_t key = (uint64_t(uint32_t(episode)) << 32) | uint32_t(t);
  if (auto hit = cached_.find(key); hit != cached_.end()) {
    lru_.splice(lru_.begin(), lru_, hit->second);
    return hit->second->second;
  }
  const Episode& ep = episodes_[episode];
  lru_.emplace_front(key, readers_[ep.file]->read_rows_u8(ep.demo, cfg_.image_key, t, 1));
  cached_[key] = lru_.begin();
  ++frames_read_;
  // At least the frame just read: the caller copies it before the next call.
  const size_t keep = std::max<size_t>(cfg_.image_cache_bytes / frame_bytes_, 1);
  while (lru_.size() > keep) {
    cached_.erase(lru_.back().first);
    lru_.pop_back();
  }
  return lru_.front().second;
}

Window SequenceSampler::get(size_t i) const {
  if (i >= index_.size())
    fail("sequence sampler: index {} out of range (size {})", i, index_.size());
  const Entry& en = index_[i];
  const Episode& ep = episodes_[en.episode];
  Window w;
  w.task_id = ep.task_id;
  w.obs.resize(static_cast<size_t>(cfg_.n_obs_steps) * obs_dim_);
  w.actions.resize(static_cast<size_t>(cfg_.horizon) * action_dim_);
  for (int k = 0; k < cfg_.horizon; ++k) {
    const int t = std::clamp(en.start + k, 0, ep.length - 1);
    std::copy_n(ep.actions.data() + static_cast<size_t>(t) * action_dim_, action_dim_,
                w.actions.data() + static_cast<size_t>(k) * action_dim_);
    if (k < cfg_.n_obs_steps)
      std::copy_n(ep.obs.data() + static_cast<size_t>(t) * obs_dim_, obs_dim_,
                  w.obs.data() + static_cast<size_t>(k) * obs_dim_);
  }
  if (!cfg_.image_key.empty()) {
    w.images.resize(static_cast<size_t>(cfg_.n_obs_steps) * frame_bytes_);
    std::lock_guard<std::mutex> lock(image_mutex_);
    for (int k = 0; k < cfg_.n_obs_steps; ++k) {
      const int t = std::clamp(en.start + k, 0, ep.length - 1);
      const auto& f = frame(en.episode, t);  // valid until the next frame() call
      std::copy(f.begin(), f.end(), w.images.begin() + static_cast<ptrdiff_t>(k * frame_bytes_));
    }
  }
  return w;
}

}  // namespace fdp::data
