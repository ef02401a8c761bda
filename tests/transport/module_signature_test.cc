// Signed parameter modules (transport/module_signature.h): keys made by the openssl command
// line, as deploy/security/make_pki.sh makes them; a verifying assembler takes only versions the
// learner's key signed, for the module, component and version it signed.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "common/error.h"
#include "transport/module_signature.h"
#include "transport/parameter_stream.h"

namespace fdp::transport {
namespace {

namespace fs = std::filesystem;

class ModuleSignature : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("fdp_signing_" + std::to_string(getpid()));
    fs::create_directories(dir_);
    for (const char* who : {"learner", "intruder"}) {
      const std::string key = dir_ + "/" + who + ".key";
      const std::string cmd = "openssl genpkey -algorithm ed25519 -out " + key +
                              " && openssl pkey -in " + key + " -pubout -out " + dir_ + "/" + who +
                              ".pub";
      ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    }
    const std::string ec =
        "openssl ecparam -name prime256v1 -genkey -noout -out " + dir_ + "/ec.key 2>/dev/null";
    ASSERT_EQ(std::system(ec.c_str()), 0);
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static std::string path(const std::string& name) { return dir_ + "/" + name; }

  static std::string dir_;
};
std::string ModuleSignature::dir_;

std::string module_bytes() {
  std::string s(150000, '\0');
  for (size_t i = 0; i < s.size(); ++i) s[i] = static_cast<char>(i * 131 + 17);
  return s;
}

// Feeds every chunk; the module if the last one completed it.
std::optional<AssembledModule> feed(ChunkAssembler& a, const std::vector<ParameterChunk>& chunks,
                                    std::string* error) {
  std::optional<AssembledModule> m;
  for (const auto& c : chunks) m = a.add(c, error);
  return m;
}

TEST_F(ModuleSignature, OnlyVersionsTheLearnerSignedAreDelivered) {
  const auto learner = ModuleSigner::load(path("learner.key"));
  const auto intruder = ModuleSigner::load(path("intruder.key"));
  ChunkAssembler a(ModuleVerifier::load(path("learner.pub")));
  const std::string bytes = module_bytes();
  std::string error;

  // Unsigned: refused, and says what the receiver wants.
  EXPECT_FALSE(feed(a, make_chunks("component.2", 2, 5, bytes), &error));
  EXPECT_NE(error.find("unsigned"), std::string::npos) << error;
  EXPECT_NE(error.find("learner.pub"), std::string::npos) << error;

  // Signed by another key.
  const auto forged = intruder.sign("component.2", 2, 5, bytes);
  EXPECT_FALSE(
      feed(a, make_chunks("component.2", 2, 5, bytes, kDefaultChunkBytes, forged), &error));
  EXPECT_NE(error.find("does not verify"), std::string::npos) << error;

  // The learner's signature of version 5, re-labelled as version 6, as another component, or
  // over other bytes (FNV hash recomputed, so only the signature can tell).
  const auto sig5 = learner.sign("component.2", 2, 5, bytes);
  EXPECT_FALSE(feed(a, make_chunks("component.2", 2, 6, bytes, kDefaultChunkBytes, sig5), &error));
  EXPECT_FALSE(feed(a, make_chunks("component.2", 3, 5, bytes, kDefaultChunkBytes, sig5), &error));
  std::string tampered = bytes;
  tampered[77777] ^= 1;
  EXPECT_FALSE(
      feed(a, make_chunks("component.2", 2, 5, tampered, kDefaultChunkBytes, sig5), &error));
  EXPECT_NE(error.find("does not verify"), std::string::npos) << error;

  // The genuine version is delivered after all of that.
  auto m = feed(a, make_chunks("component.2", 2, 5, bytes, kDefaultChunkBytes, sig5), &error);
  ASSERT_TRUE(m) << error;
  EXPECT_EQ(m->bytes, bytes);
  a.accepted("component.2", 5);

  // A replay of an older signed version is refused by the version order.
  const auto sig4 = learner.sign("component.2", 2, 4, bytes);
  EXPECT_FALSE(feed(a, make_chunks("component.2", 2, 4, bytes, kDefaultChunkBytes, sig4), &error));
  EXPECT_NE(error.find("not newer"), std::string::npos) << error;
}

TEST_F(ModuleSignature, ChunksThatDisagreeOnTheSignatureDiscardTheVersion) {
  const auto learner = ModuleSigner::load(path("learner.key"));
  ChunkAssembler a(ModuleVerifier::load(path("learner.pub")));
  const std::string bytes = module_bytes();
  auto chunks = make_chunks("router", -1, 1, bytes, 40000, learner.sign("router", -1, 1, bytes));
  ASSERT_GE(chunks.size(), 3u);
  chunks[1].signature[0] ^= 1;
  std::string error;
  EXPECT_FALSE(a.add(chunks[0], &error));
  EXPECT_FALSE(a.add(chunks[1], &error));
  EXPECT_NE(error.find("disagree"), std::string::npos) << error;
  EXPECT_EQ(a.pending(), 0u);
  // An oversized signature is refused before it is kept.
  auto c = chunks[0];
  c.signature.resize(4096);
  EXPECT_FALSE(a.add(c, &error));
  EXPECT_NE(error.find("4096-byte signature"), std::string::npos) << error;
}

TEST_F(ModuleSignature, UnusableKeyFilesAreNamed) {
  auto message = [](auto&& f) {
    try {
      f();
    } catch (const fdp::InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message([] { ModuleSigner::load(path("absent.key")); }).find("absent.key"),
            std::string::npos);
  EXPECT_NE(message([] { ModuleSigner::load(path("ec.key")); }).find("Ed25519 key is needed"),
            std::string::npos);
  EXPECT_NE(message([] { ModuleSigner::load(path("learner.pub")); }).find("not a PEM private"),
            std::string::npos);
  std::ofstream(path("garbage.pub")) << "not a key\n";
  EXPECT_NE(message([] { ModuleVerifier::load(path("garbage.pub")); }).find("garbage.pub"),
            std::string::npos);
  // A verifier also takes the private key's public half.
  const auto learner = ModuleSigner::load(path("learner.key"));
  const std::string bytes = module_bytes();
  EXPECT_TRUE(ModuleVerifier::load(path("learner.key"))
                  .verify("encoder", -1, 9, bytes, learner.sign("encoder", -1, 9, bytes)));
}

}  // namespace
}  // namespace fdp::transport
