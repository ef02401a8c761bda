// Checkpoints: bitwise round trip, selective loading, and named errors for bad files.
#include <gtest/gtest.h>

#include <ATen/CPUGeneratorImpl.h>
#include <sys/resource.h>

#include <filesystem>
#include <fstream>

#include "common/error.h"
#include "fdp/checkpoint.pb.h"
#include "policy/checkpoint.h"
#include "policy/config.h"
#include "policy/model.h"
#include "policy/policy.h"
#include "policy/toy_task.h"

namespace fdp::policy {
namespace {

std::string tmp(const std::string& name) { return testing::TempDir() + "/" + name; }

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

class CheckpointTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto policy = Policy::from_config(toy::config(3, 16));
    auto gen = at::make_generator<at::CPUGeneratorImpl>(2);
    auto data = toy::sample_batch(policy.config(), 64, gen);
    policy.fit_normaliser(data.obs.low_dim.flatten(0, 1), data.actions.flatten(0, 1));
    for (int i = 0; i < 3; ++i) policy.train_step(data);
    policy.set_component_frozen(2, true);
    policy.save(path_);
  }
  std::string path_ = tmp("ckpt.pb");
};

TEST_F(CheckpointTest, RoundTripIsBitwise) {
  auto a = Policy::load(path_);
  a.save(tmp("ckpt2.pb"));
  EXPECT_EQ(read_bytes(path_), read_bytes(tmp("ckpt2.pb")));
  auto b = Policy::load(tmp("ckpt2.pb"));
  const auto modules = a.inference_model().module_names();
  ASSERT_FALSE(modules.empty());
  EXPECT_EQ(b.inference_model().module_names(), modules);
  for (const auto& module : modules) {
    auto pa = a.inference_model().module_parameters(module);
    auto pb_ = b.inference_model().module_parameters(module);
    // A loop over nothing would check nothing; only this config's encoder has no parameters.
    if (module != "encoder") {
      ASSERT_FALSE(pa.empty()) << module;
    }
    ASSERT_EQ(pa.size(), pb_.size()) << module;
    for (size_t i = 0; i < pa.size(); ++i) {
      EXPECT_EQ(pa[i].first, pb_[i].first) << module;
      EXPECT_TRUE(torch::equal(pa[i].second, pb_[i].second)) << module << " " << pa[i].first;
    }
  }
  auto obs = toy::observation(0.4, 2, a.config());
  EXPECT_TRUE(torch::equal(a.act(obs, 5).actions, b.act(obs, 5).actions));
  EXPECT_TRUE(b.component_frozen(2));
  EXPECT_FALSE(b.component_frozen(0));
  EXPECT_EQ(b.step(), 3);
}

// Regression: a module whose last tensor has the wrong shape used to overwrite the tensors
// before it, leaving a half-loaded model (a streamed or checkpoint module must apply whole or
// not at all).
TEST(ModuleLoading, BadModuleLeavesTheModelUntouched) {
  PolicyModel m(default_low_dim_config(6, 2, 2));
  auto before = m.module_parameters("component.1");
  ASSERT_GE(before.size(), 2u);  // a tensor before the bad last one, which must stay untouched
  std::vector<torch::Tensor> saved;
  for (auto& [name, t] : before) saved.push_back(t.clone());
  NamedTensors bad;
  for (auto& [name, t] : before) bad.emplace_back(name, torch::full_like(t, 3.f));
  bad.back().second = torch::zeros({bad.back().second.numel() + 1});
  EXPECT_THROW(m.load_module("component.1", bad, "test"), InputError);
  auto after = m.module_parameters("component.1");
  ASSERT_EQ(after.size(), saved.size());
  for (size_t i = 0; i < after.size(); ++i) {
    EXPECT_TRUE(torch::equal(after[i].second, saved[i])) << after[i].first << " was modified";
  }
}

// Module bytes round-trip through encode/decode (what parameter streaming sends).
TEST(ModuleLoading, EncodeDecodeRoundTrip) {
  PolicyModel m(default_low_dim_config(6, 2, 2));
  checkpoint::Module mod{"component.0", 0x1234, 77, true, m.module_parameters("component.0")};
  ASSERT_FALSE(mod.tensors.empty());
  auto back = checkpoint::decode_module(checkpoint::encode_module(mod), "test");
  EXPECT_EQ(back.name, "component.0");
  EXPECT_EQ(back.arch_hash, 0x1234u);
  EXPECT_EQ(back.param_version, 77u);
  EXPECT_TRUE(back.frozen);
  ASSERT_EQ(back.tensors.size(), mod.tensors.size());
  for (size_t i = 0; i < mod.tensors.size(); ++i) {
    EXPECT_EQ(back.tensors[i].first, mod.tensors[i].first);
    EXPECT_TRUE(torch::equal(back.tensors[i].second, mod.tensors[i].second));
  }
  EXPECT_THROW(checkpoint::decode_module("\xff\xff\xff", "garbage"), InputError);
}

// A tensor whose shape product overflows int64 must not pass the size check by wrapping to the
// size of the data it carries ([2^33, 2^33] wraps to 4 elements; torch would then be asked for
// a 2^66-element tensor). Before, the wrapped count matched 16 bytes of data.
TEST(ModuleLoading, OverflowingTensorShapeIsRefused) {
  pb::ModuleProto proto;
  proto.set_name("component.0");
  auto* t = proto.add_tensors();
  t->set_name("w");
  t->add_shape(int64_t(1) << 33);
  t->add_shape(int64_t(1) << 33);
  t->set_data(std::string(16, '\0'));
  std::string bytes;
  proto.SerializeToString(&bytes);
  auto err = error_of([&] { checkpoint::decode_module(bytes, "streamed component.0"); });
  EXPECT_NE(err.find("streamed component.0: tensor 'w' of shape 8589934592x8589934592 needs more "
                     "than the 16 bytes it has"),
            std::string::npos)
      << err;
}

TEST_F(CheckpointTest, OneModuleLoadsAlone) {
  auto c = checkpoint::read(path_, {"component.1"});
  EXPECT_EQ(c.modules.size(), 1u);
  // Inference modules, normaliser, train/ copies, optimizer moments, noise generator.
  EXPECT_EQ(c.header.modules_size(), 3 + 2 + 1 + 5 + 2);
  EXPECT_TRUE(c.modules.at("component.1").frozen == false);
  EXPECT_NE(c.modules.at("component.1").arch_hash, 0u);
  EXPECT_EQ(c.modules.at("component.1").param_version, 3u);
}

TEST_F(CheckpointTest, TruncatedFileNamesTheModule) {
  auto bytes = read_bytes(path_);
  write_bytes(tmp("trunc.pb"), bytes.substr(0, bytes.size() * 2 / 3));
  auto err = error_of([&] { Policy::load(tmp("trunc.pb")); });
  EXPECT_NE(err.find("trunc.pb"), std::string::npos) << err;
  EXPECT_NE(err.find("truncated"), std::string::npos) << err;
  EXPECT_NE(err.find("module '"), std::string::npos) << err;
}

TEST_F(CheckpointTest, CorruptByteIsCaughtByTheContentHash) {
  auto bytes = read_bytes(path_);
  bytes[bytes.size() - 10] ^= 0x40;  // inside the last module's tensor data
  write_bytes(tmp("corrupt.pb"), bytes);
  auto err = error_of([&] { Policy::load(tmp("corrupt.pb")); });
  EXPECT_NE(err.find("content hash"), std::string::npos) << err;
  EXPECT_NE(err.find("module 'rng'"), std::string::npos) << err;  // the last one written
}

// What a server loads: the inference modules only. The training state is not even read: a
// corrupt noise-state module (the last one) fails the full load and not this one.
TEST_F(CheckpointTest, InferenceOnlyLoadSkipsTheTrainingStateAndActsTheSame) {
  auto bytes = read_bytes(path_);
  bytes[bytes.size() - 10] ^= 0x40;  // inside 'rng', a training module
  write_bytes(tmp("corrupt_rng.pb"), bytes);
  EXPECT_NE(error_of([&] { Policy::load(tmp("corrupt_rng.pb")); }).find("module 'rng'"),
            std::string::npos);
  auto served = Policy::load(tmp("corrupt_rng.pb"), {.training_state = false});
  auto full = Policy::load(path_);
  auto obs = toy::observation(0.4, 2, full.config());
  EXPECT_TRUE(torch::equal(full.act(obs, 5).actions, served.act(obs, 5).actions));
  EXPECT_TRUE(served.component_frozen(2));
  auto gen = at::make_generator<at::CPUGeneratorImpl>(3);
  const auto batch = toy::sample_batch(served.config(), 8, gen);
  EXPECT_NE(error_of([&] { served.train_step(batch); }).find("without its training state"),
            std::string::npos);
}

TEST_F(CheckpointTest, WrongArchitectureNamesModuleAndField) {
  auto c = checkpoint::read(path_);
  // Same file, but the header's config claims component 1 is wider.
  auto header = c.header;
  header.mutable_config()->mutable_components(1)->mutable_mlp()->set_width(64);
  std::vector<checkpoint::Module> modules;
  for (const auto& e : c.header.modules()) modules.push_back(c.modules.at(e.name()));
  checkpoint::write(tmp("arch.pb"), header, modules);
  auto err = error_of([&] { Policy::load(tmp("arch.pb")); });
  EXPECT_NE(err.find("component.1"), std::string::npos) << err;
  EXPECT_NE(err.find("arch hash"), std::string::npos) << err;
  EXPECT_NE(err.find("mlp(w64"), std::string::npos) << err;
}

TEST_F(CheckpointTest, MissingModuleIsNamed) {
  auto c = checkpoint::read(path_);
  std::vector<checkpoint::Module> modules;
  for (const auto& e : c.header.modules()) {
    if (e.name() != "router") modules.push_back(c.modules.at(e.name()));
  }
  checkpoint::write(tmp("missing.pb"), c.header, modules);
  auto err = error_of([&] { Policy::load(tmp("missing.pb")); });
  EXPECT_NE(err.find("module 'router' missing"), std::string::npos) << err;
}

TEST_F(CheckpointTest, TensorShapeMismatchIsNamed) {
  auto c = checkpoint::read(path_);
  std::vector<checkpoint::Module> modules;
  for (const auto& e : c.header.modules()) modules.push_back(c.modules.at(e.name()));
  for (auto& m : modules) {
    if (m.name == "router") m.tensors[0].second = torch::zeros({3, 3});
  }
  checkpoint::write(tmp("shape.pb"), c.header, modules);
  auto err = error_of([&] { Policy::load(tmp("shape.pb")); });
  EXPECT_NE(err.find("router"), std::string::npos) << err;
  EXPECT_NE(err.find("[3, 3]"), std::string::npos) << err;
}

// A checkpoint's weights and normaliser are checked, not only their framing: NaN weights would
// answer every request with NaN, a normaliser of the wrong dimension fails far from the file (or
// broadcasts silently), a zero action scale divides by zero. Before, all of these loaded.
TEST_F(CheckpointTest, NonFiniteWeightsAndBadNormalisersAreNamed) {
  auto c = checkpoint::read(path_);
  auto write_with = [&](const std::string& name,
                        const std::function<void(std::vector<checkpoint::Module>&)>& edit) {
    std::vector<checkpoint::Module> modules;
    for (const auto& e : c.header.modules()) {
      auto m = c.modules.at(e.name());
      for (auto& [n, t] : m.tensors) t = t.clone();  // edits must not reach the other files
      modules.push_back(std::move(m));
    }
    edit(modules);
    checkpoint::write(tmp(name), c.header, modules);
    return error_of([&] { Policy::load(tmp(name)); });
  };
  auto module = [](std::vector<checkpoint::Module> & ms, const std::string& name) -> auto& {
    for (auto& m : ms)
      if (m.name == name) return m;
    throw std::runtime_error("no module " + name);
  };
  auto err = write_with("nan_weight.pb", [&](auto& ms) {
    module(ms, "component.2").tensors[0].second.flatten()[5] = std::nanf("");
  });
  EXPECT_NE(err.find("component.2"), std::string::npos) << err;
  EXPECT_NE(err.find("1 NaN or Inf values (the first at flat index 5)"), std::string::npos) << err;

  err = write_with("inf_router.pb", [&](auto& ms) {
    module(ms, "router").tensors.back().second.flatten()[0] = INFINITY;
  });
  EXPECT_NE(err.find("router"), std::string::npos) << err;
  EXPECT_NE(err.find("NaN or Inf"), std::string::npos) << err;

  const int64_t obs_dim = c.header.config().obs_dim();
  err = write_with("norm_shape.pb", [&](auto& ms) {
    module(ms, "normaliser").tensors[0].second = torch::ones({obs_dim + 1});
  });
  EXPECT_NE(err.find("module 'normaliser'"), std::string::npos) << err;
  EXPECT_NE(err.find(fmt::format("'obs.scale' has shape [{}], the config's observation dimension "
                                 "is {}",
                                 obs_dim + 1, obs_dim)),
            std::string::npos)
      << err;

  err = write_with("norm_nan.pb", [&](auto& ms) {
    module(ms, "normaliser").tensors[3].second[1] = std::nanf("");
  });
  EXPECT_NE(err.find("'action.offset' holds NaN or Inf (at index 1)"), std::string::npos) << err;

  err = write_with("norm_zero.pb",
                   [&](auto& ms) { module(ms, "normaliser").tensors[2].second[0] = 0.f; });
  EXPECT_NE(err.find("'action.scale' is 0 at index 0"), std::string::npos) << err;

  err = write_with("norm_names.pb", [&](auto& ms) {
    std::swap(module(ms, "normaliser").tensors[0], module(ms, "normaliser").tensors[1]);
  });
  EXPECT_NE(err.find("tensor 0 is 'obs.offset', expected 'obs.scale'"), std::string::npos) << err;

  // The untouched file still loads: the checks refuse only what is wrong.
  EXPECT_EQ(write_with("fine.pb", [](auto&) {}), "");
}

// A write that cannot finish (here a file-size limit, as a full disk would) leaves the old
// checkpoint byte for byte and no temporary behind, and says so. test_main's prepare_process
// ignores SIGXFSZ, so the limit is an EFBIG error rather than the end of the process.
TEST_F(CheckpointTest, AFailedWriteLeavesTheOldFileAndNoTemporary) {
  const auto before = read_bytes(path_);
  ASSERT_GT(before.size(), 8192u);
  auto policy = Policy::load(path_);
  rlimit old_limit{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old_limit), 0);
  rlimit small = old_limit;
  small.rlim_cur = 4096;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
  const auto err = error_of([&] { policy.save(path_); });
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &old_limit), 0);
  EXPECT_NE(err.find("checkpoint " + path_), std::string::npos) << err;
  EXPECT_NE(err.find("File too large"), std::string::npos) << err;
  EXPECT_NE(err.find("the old file is untouched"), std::string::npos) << err;
  EXPECT_EQ(read_bytes(path_), before) << "the old checkpoint changed";
  const auto dir = std::filesystem::path(path_).parent_path();
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    EXPECT_EQ(e.path().filename().string().rfind("ckpt.pb.tmp", 0), std::string::npos)
        << "temporary left behind: " << e.path();
  }
  policy.save(path_);  // without the limit the same save succeeds
  EXPECT_NO_THROW(Policy::load(path_));
}

TEST_F(CheckpointTest, NotACheckpoint) {
  write_bytes(tmp("garbage.pb"), "hello, this is not a checkpoint at all");
  EXPECT_NE(error_of([&] { Policy::load(tmp("garbage.pb")); }).find("garbage.pb"),
            std::string::npos);
  write_bytes(tmp("empty.pb"), "");
  EXPECT_NE(error_of([&] { Policy::load(tmp("empty.pb")); }).find("no header"), std::string::npos);
  EXPECT_NE(error_of([&] { Policy::load(tmp("absent.pb")); }).find("cannot open"),
            std::string::npos);
}

// The MoE baseline is an architecture like the others: it trains, saves, loads and acts.
TEST(CheckpointMoe, MoeBaselineRoundTripsAndActs) {
  auto config = toy::config(1, 16);
  config.clear_components();
  auto* m = config.add_components()->mutable_moe_mlp();
  m->set_width(16);
  m->set_depth(2);
  m->set_experts(3);
  m->set_top_k(2);
  auto policy = Policy::from_config(config);
  auto gen = at::make_generator<at::CPUGeneratorImpl>(2);
  auto data = toy::sample_batch(policy.config(), 64, gen);
  policy.fit_normaliser(data.obs.low_dim.flatten(0, 1), data.actions.flatten(0, 1));
  for (int i = 0; i < 3; ++i) policy.train_step(data);
  policy.save(tmp("moe.pb"));
  auto loaded = Policy::load(tmp("moe.pb"));
  auto obs = toy::observation(0.4, 2, policy.config());
  EXPECT_TRUE(torch::equal(policy.act(obs, 5).actions, loaded.act(obs, 5).actions));
  EXPECT_EQ(loaded.config().components(0).moe_mlp().experts(), 3);
}

TEST(Config, MoeAndSpecialisationSettingsAreChecked) {
  const std::string base = "obs_dim: 3 action_dim: 2 ";
  auto bad_k = error_of([&] {
    Policy::from_config(
        parse_config(base + "components { moe_mlp { experts: 2 top_k: 3 } }", "moe"));
  });
  EXPECT_NE(bad_k.find("top_k 3"), std::string::npos) << bad_k;
  auto one = error_of([&] {
    parse_config(base + "components { mlp {} } train { router_specialisation: 0.1 }", "spec");
  });
  EXPECT_NE(one.find("K = 1"), std::string::npos) << one;
  auto nan = error_of([&] {
    parse_config(base +
                     "components { mlp {} } components { mlp {} } "
                     "train { router_specialisation: nan }",
                 "spec");
  });
  EXPECT_NE(nan.find("router_specialisation nan"), std::string::npos) << nan;
  EXPECT_NO_THROW(parse_config(
      base + "components { mlp {} } components { mlp {} } train { router_specialisation: 0.1 }",
      "ok"));
}

TEST(Config, UnknownFieldNamesTheLine) {
  const std::string text =
      "obs_dim: 3\naction_dim: 2\ncomponents { mlp { width: 8 } }\nrouter { hiden: 5 }\n";
  auto err = error_of([&] { parse_config(text, "bad.pbtxt"); });
  EXPECT_NE(err.find("bad.pbtxt"), std::string::npos) << err;
  EXPECT_NE(err.find("line 4"), std::string::npos) << err;
  EXPECT_NE(err.find("hiden"), std::string::npos) << err;
  auto ok =
      parse_config("obs_dim: 3 action_dim: 2 components { mlp {} } components { unet1d {} }", "ok");
  EXPECT_EQ(ok.components_size(), 2);
  EXPECT_EQ(ok.horizon(), 16);
  auto bad = error_of(
      [&] { parse_config("obs_dim: 3 action_dim: 2 horizon: 4 components { mlp {} }", "h"); });
  EXPECT_NE(bad.find("horizon 4"), std::string::npos) << bad;
}

}  // namespace
}  // namespace fdp::policy
