#pragma once
// Signed parameter modules, independent of DDS-Security: the learner signs every version it
// streams with an Ed25519 key (OpenSSL's libcrypto), and a receiver started with the matching
// public key (ChunkAssembler with a verifier) refuses versions that are unsigned or do not
// verify. The signature covers the statement
//   "fdp-module-v1" NUL name NUL component NUL version NUL size NUL SHA-512(bytes)
// so it cannot be moved to another module, component or version; replays of older versions are
// refused by the assembler's version order. deploy/security/make_pki.sh writes a key pair
// (learner_signing.key / learner_signing.pub).
//
//   auto signer = ModuleSigner::load("pki/learner_signing.key");          // fdp_learner --sign-key
//   auto chunks = make_chunks(name, component, version, bytes, kDefaultChunkBytes,
//                             signer.sign(name, component, version, bytes));
//   ChunkAssembler a(ModuleVerifier::load("pki/learner_signing.pub"));   // --learner-key
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace fdp::transport {

inline constexpr size_t kSignatureBytes = 64;  // Ed25519

class ModuleSigner {
 public:
  // A PEM Ed25519 private key; fdp::InputError naming the file if it is missing, not PEM or
  // not an Ed25519 key.
  static ModuleSigner load(const std::string& private_key_path);
  std::vector<uint8_t> sign(const std::string& name, int32_t component, uint64_t version,
                            const std::string& bytes) const;
  const std::string& key_path() const { return path_; }

 private:
  std::shared_ptr<void> key_;  // EVP_PKEY
  std::string path_;
};

class ModuleVerifier {
 public:
  // A PEM Ed25519 public key (or a private key, whose public half is used).
  static ModuleVerifier load(const std::string& public_key_path);
  bool verify(const std::string& name, int32_t component, uint64_t version,
              const std::string& bytes, const std::vector<uint8_t>& signature) const;
  const std::string& key_path() const { return path_; }

 private:
  std::shared_ptr<void> key_;  // EVP_PKEY
  std::string path_;
};

}  // namespace fdp::transport
