// Checkpoints: bitwise round trip, selective loading, and named errors for bad files.
#include <gtest/gtest.h>

#include <ATen/CPUGeneratorImpl.h>

#include <fstream>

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
  for (const auto& module : a.inference_model().module_names()) {
    auto pa = a.inference_model().module_parameters(module);
    auto pb_ = b.inference_model().module_parameters(module);
    for (size_t i = 0; i < pa.size(); ++i) EXPECT_TRUE(torch::equal(pa[i].second, pb_[i].second));
  }
  auto obs = toy::observation(0.4, 2, a.config());
  EXPECT_TRUE(torch::equal(a.act(obs, 5).actions, b.act(obs, 5).actions));
  EXPECT_TRUE(b.component_frozen(2));
  EXPECT_FALSE(b.component_frozen(0));
  EXPECT_EQ(b.step(), 3);
}

TEST_F(CheckpointTest, OneModuleLoadsAlone) {
  auto c = checkpoint::read(path_, {"component.1"});
  EXPECT_EQ(c.modules.size(), 1u);
  EXPECT_EQ(c.header.modules_size(), 3 + 2 + 1 + 5);  // inference, normaliser, train/ copies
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
  EXPECT_NE(err.find("train/component.2"), std::string::npos) << err;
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

TEST_F(CheckpointTest, NotACheckpoint) {
  write_bytes(tmp("garbage.pb"), "hello, this is not a checkpoint at all");
  EXPECT_NE(error_of([&] { Policy::load(tmp("garbage.pb")); }).find("garbage.pb"),
            std::string::npos);
  write_bytes(tmp("empty.pb"), "");
  EXPECT_NE(error_of([&] { Policy::load(tmp("empty.pb")); }).find("no header"), std::string::npos);
  EXPECT_NE(error_of([&] { Policy::load(tmp("absent.pb")); }).find("cannot open"),
            std::string::npos);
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
