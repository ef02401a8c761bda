// Diffusion Policy sequence sampler: window count, edge padding, key order, splits, task ids,
// checked against a direct re-implementation of diffusion_policy's SequenceSampler indices.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <set>
#include <utility>

#include "common/error.h"
#include "data/dataset.h"
#include "data/sequence_sampler.h"

namespace fdp::data {
namespace {
namespace fs = std::filesystem;

// Demo i of length T: obs a[t] = {i, t}, b[t] = {10 t}; actions[t] = {t, -t, i}.
std::string write_file(const std::string& name, const std::vector<int>& lengths, int task_id) {
  const auto path =
      (fs::temp_directory_path() / (name + std::to_string(::getpid()) + ".hdf5")).string();
  DatasetWriter w(path, "{}");
  for (size_t i = 0; i < lengths.size(); ++i) {
    const int T = lengths[i];
    Demo d;
    d.task_id = task_id;
    std::vector<double> a, b, act;
    for (int t = 0; t < T; ++t) {
      a.push_back(i), a.push_back(t);
      b.push_back(10 * t);
      act.push_back(t), act.push_back(-t), act.push_back(i);
    }
    d.obs.emplace_back("a", Array::float64({size_t(T), 2}, a));
    d.obs.emplace_back("b", Array::float64({size_t(T), 1}, b));
    d.actions = Array::float64({size_t(T), 3}, act);
    w.add(d);
  }
  w.commit(0.34, 1);
  return path;
}

TEST(data_sampler, WindowsMatchDiffusionPolicyPadding) {
  const auto path = write_file("sampler", {5, 9}, 3);
  SamplerConfig cfg;
  cfg.horizon = 4;
  cfg.n_obs_steps = 2;
  cfg.n_action_steps = 3;
  cfg.obs_keys = {"b", "a"};  // order is the caller's
  SequenceSampler s({path}, cfg);
  EXPECT_EQ(s.obs_dim(), 3);
  EXPECT_EQ(s.action_dim(), 3);
  EXPECT_EQ(s.num_episodes(), 2);
  // Per episode: L - H + (To - 1) + (Ta - 1) + 1 windows.
  ASSERT_EQ(s.size(), size_t((5 - 4 + 1 + 2 + 1) + (9 - 4 + 1 + 2 + 1)));
  // Reference: diffusion_policy's create_indices with pad_before = To - 1, pad_after = Ta - 1.
  size_t k = 0;
  for (int ep = 0; ep < 2; ++ep) {
    const int L = ep == 0 ? 5 : 9;
    for (int start = -1; start <= L - 4 + 2; ++start, ++k) {
      Window w = s.get(k);
      EXPECT_EQ(w.task_id, 3);
      ASSERT_EQ(w.obs.size(), 2u * 3u);
      ASSERT_EQ(w.actions.size(), 4u * 3u);
      for (int h = 0; h < 4; ++h) {
        const int t = std::min(std::max(start + h, 0), L - 1);  // edge replication
        EXPECT_EQ(w.actions[h * 3 + 0], t) << "ep " << ep << " start " << start << " h " << h;
        EXPECT_EQ(w.actions[h * 3 + 1], -t);
        EXPECT_EQ(w.actions[h * 3 + 2], ep);
        if (h < 2) {
          EXPECT_EQ(w.obs[h * 3 + 0], 10 * t);  // key "b" first
          EXPECT_EQ(w.obs[h * 3 + 1], ep);
          EXPECT_EQ(w.obs[h * 3 + 2], t);
        }
      }
    }
  }
  // First window: obs = [frame 0, frame 0], actions = [0, 0, 1, 2]; last window of episode 0
  // ends with the last action repeated Ta - 1 = 2 times.
  Window first = s.get(0);
  EXPECT_EQ(first.obs[0], first.obs[3]);
  EXPECT_EQ(first.actions[0], 0);
  EXPECT_EQ(first.actions[3], 0);
  EXPECT_EQ(first.actions[6], 1);
  Window last0 = s.get(4);
  EXPECT_EQ(last0.actions[0], 3);
  EXPECT_EQ(last0.actions[3], 4);
  EXPECT_EQ(last0.actions[6], 4);
  EXPECT_EQ(last0.actions[9], 4);
  EXPECT_THROW(s.get(s.size()), InputError);
  fs::remove(path);
}

TEST(data_sampler, SplitsTaskIdsAndSeveralFiles) {
  const auto p1 = write_file("s1_", {20, 20, 20}, 0);
  const auto p2 = write_file("s2_", {30}, 7);
  SamplerConfig cfg;  // DP defaults: H 16, To 2, Ta 8
  cfg.obs_keys = {"a"};
  SequenceSampler all({p1, p2}, cfg);
  EXPECT_EQ(all.num_episodes(), 4);
  EXPECT_EQ(all.size(), size_t(3 * (20 - 16 + 1 + 7 + 1) + (30 - 16 + 1 + 7 + 1)));
  EXPECT_EQ(all.get(0).task_id, 0);
  EXPECT_EQ(all.get(all.size() - 1).task_id, 7);
  cfg.split = "valid";
  SequenceSampler valid({p1}, cfg);
  EXPECT_EQ(valid.num_episodes(), 1);
  cfg.split = "train";
  cfg.task_id = 5;
  SequenceSampler train({p1}, cfg);
  EXPECT_EQ(train.num_episodes(), 2);
  EXPECT_EQ(train.get(0).task_id, 5);
  fs::remove(p1);
  fs::remove(p2);
}

TEST(data_sampler, BadConfigurationsFailClearly) {
  const auto p = write_file("bad_", {10}, 0);
  SamplerConfig cfg;
  cfg.obs_keys = {"nope"};
  try {
    SequenceSampler s({p}, cfg);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no obs/nope"), std::string::npos) << e.what();
  }
  cfg.obs_keys = {"a"};
  cfg.n_obs_steps = 20;
  EXPECT_THROW(SequenceSampler({p}, cfg), InputError);
  cfg.n_obs_steps = 2;
  cfg.split = "test";
  EXPECT_THROW(SequenceSampler({p}, cfg), InputError);
  fs::remove(p);
}

// Demo i of length T with low-dim a[t] = 100 i + t and frames img[t] (H x W x 3) whose every byte
// is (7 i + t) mod 256 but for pixel (0, 0, c) = c: the frame's identity is in its bytes, its
// layout in its corner.
std::string write_image_file(const std::string& name, const std::vector<int>& lengths, int h,
                             int w) {
  const auto path =
      (fs::temp_directory_path() / (name + std::to_string(::getpid()) + ".hdf5")).string();
  DatasetWriter wr(path, "{}");
  for (size_t i = 0; i < lengths.size(); ++i) {
    const size_t T = lengths[i];
    Demo d;
    std::vector<double> a, act;
    std::vector<uint8_t> img;
    for (size_t t = 0; t < T; ++t) {
      a.push_back(100 * i + t);
      act.push_back(t);
      for (int k = 0; k < h * w * 3; ++k) img.push_back(k < 3 ? k : uint8_t(7 * i + t));
    }
    d.obs.emplace_back("a", Array::float64({T, 1}, a));
    d.obs.emplace_back("cam", Array::bytes({T, size_t(h), size_t(w), 3}, img));
    d.actions = Array::float64({T, 1}, act);
    wr.add(d);
  }
  wr.commit(0, 0);
  return path;
}

// Image windows carry the same (edge-padded) frames as their low-dim rows, read as windows need
// them and held in a bounded cache.
TEST(data_sampler, ImageWindowsFollowTheLowDimRowsAndTheCacheIsBounded) {
  const int h = 6, w = 5;
  const auto p = write_image_file("img_", {9, 12}, h, w);
  SamplerConfig cfg;
  cfg.obs_keys = {"a"};
  cfg.image_key = "cam";
  SequenceSampler s({p}, cfg);
  EXPECT_EQ(s.image_height(), h);
  EXPECT_EQ(s.image_width(), w);
  EXPECT_EQ(s.frames_read(), 0u) << "frames are read when a window needs them";
  const size_t frame = size_t(h) * w * 3;
  std::set<std::pair<int, int>> needed;  // (demo, t) of every frame some window holds
  for (size_t i = 0; i < s.size(); ++i) {
    const auto win = s.get(i);
    ASSERT_EQ(win.images.size(), cfg.n_obs_steps * frame);
    for (int k = 0; k < cfg.n_obs_steps; ++k) {
      const int demo = static_cast<int>(win.obs[k]) / 100, t = static_cast<int>(win.obs[k]) % 100;
      const uint8_t* f = win.images.data() + k * frame;
      EXPECT_EQ(f[0], 0);
      EXPECT_EQ(f[2], 2);
      EXPECT_EQ(f[3], uint8_t(7 * demo + t)) << "window " << i << " step " << k;
      EXPECT_EQ(f[frame - 1], uint8_t(7 * demo + t));
      needed.emplace(demo, t);
    }
  }
  const uint64_t all = s.frames_read();
  EXPECT_EQ(all, needed.size()) << "each frame read once when the cache holds them all";
  for (size_t i = 0; i < s.size(); ++i) s.get(i);
  EXPECT_EQ(s.frames_read(), all);

  cfg.image_cache_bytes = 3 * frame;  // three frames
  SequenceSampler small({p}, cfg);
  for (int pass = 0; pass < 2; ++pass)
    for (size_t i = 0; i < small.size(); ++i) small.get(i);
  EXPECT_GT(small.frames_read(), needed.size()) << "an evicted frame is read again";
  fs::remove(p);
}

TEST(data_sampler, ImageKeysAreNamedWhenMissingMisusedOrMismatched) {
  const auto p = write_image_file("imgbad_", {9}, 6, 5);
  const auto q = write_image_file("imgbad2_", {9}, 4, 5);
  SamplerConfig cfg;
  cfg.obs_keys = {"a", "cam"};
  auto expect_error = [&](const std::vector<std::string>& files, const std::string& needle) {
    try {
      SequenceSampler s(files, cfg);
      ADD_FAILURE() << "no error, wanted '" << needle << "'";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_error({p}, "name it as the image key");
  cfg.obs_keys = {"a"};
  cfg.image_key = "nope";
  expect_error({p}, "no obs/nope (the image key)");
  cfg.image_key = "a";
  expect_error({p}, "expected RGB frames [T, H, W, 3]");
  cfg.image_key = "cam";
  expect_error({p, q}, "frames are 5x4, earlier demos' 5x6");
  fs::remove(p);
  fs::remove(q);
}

// Rows of a uint8 dataset read as a hyperslab, and out-of-range rows refused by name.
TEST(data_reader, ImageRowsAreReadAsHyperslabsAndBoundsAreChecked) {
  const auto p = write_image_file("rows_", {9}, 2, 2);
  DatasetReader r(p);
  auto rows = r.read_rows_u8("demo_0", "cam", 3, 2);
  ASSERT_EQ(rows.size(), 2u * 12);
  EXPECT_EQ(rows[3], 3);
  EXPECT_EQ(rows[12 + 3], 4);
  EXPECT_THROW(r.read_rows_u8("demo_0", "cam", 8, 2), InputError);
  EXPECT_THROW(r.read_rows_u8("demo_0", "a", 0, 1), InputError);
  EXPECT_THROW(r.read_rows_u8("demo_0", "zzz", 0, 1), InputError);
  fs::remove(p);
}

}  // namespace
}  // namespace fdp::data
