#include "transport/module_signature.h"

#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/sha.h>

#include <cstdio>

#include "common/error.h"

namespace fdp::transport {
namespace {

std::string statement(const std::string& name, int32_t component, uint64_t version,
                      const std::string& bytes) {
  unsigned char digest[SHA512_DIGEST_LENGTH];
  SHA512(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size(), digest);
  std::string s = "fdp-module-v1";
  s += '\0';
  s += name;
  s += '\0';
  s += std::to_string(component);
  s += '\0';
  s += std::to_string(version);
  s += '\0';
  s += std::to_string(bytes.size());
  s += '\0';
  s.append(reinterpret_cast<const char*>(digest), sizeof digest);
  return s;
}

std::shared_ptr<void> read_key(const std::string& path, bool private_key, const char* flag) {
  FILE* f = std::fopen(path.c_str(), "r");
  if (!f) fail("{} {}: cannot open the key file", flag, path);
  EVP_PKEY* key = private_key ? PEM_read_PrivateKey(f, nullptr, nullptr, nullptr)
                              : PEM_read_PUBKEY(f, nullptr, nullptr, nullptr);
  if (!key && !private_key) {  // a private key also names its public half
    std::rewind(f);
    key = PEM_read_PrivateKey(f, nullptr, nullptr, nullptr);
  }
  std::fclose(f);
  if (!key) fail("{} {}: not a PEM {} key", flag, path, private_key ? "private" : "public");
  std::shared_ptr<void> owned(key, [](void* k) { EVP_PKEY_free(static_cast<EVP_PKEY*>(k)); });
  if (EVP_PKEY_id(key) != EVP_PKEY_ED25519) {
    fail("{} {}: an Ed25519 key is needed, this one is {}", flag, path,
         OBJ_nid2sn(EVP_PKEY_id(key)));
  }
  return owned;
}

using Ctx = std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)>;

}  // namespace

ModuleSigner ModuleSigner::load(const std::string& path) {
  ModuleSigner s;
  s.key_ = read_key(path, true, "--sign-key");
  s.path_ = path;
  return s;
}

std::vector<uint8_t> ModuleSigner::sign(const std::string& name, int32_t component,
                                        uint64_t version, const std::string& bytes) const {
  const std::string msg = statement(name, component, version, bytes);
  Ctx ctx(EVP_MD_CTX_new(), EVP_MD_CTX_free);
  std::vector<uint8_t> sig(kSignatureBytes);
  size_t len = sig.size();
  if (!ctx ||
      EVP_DigestSignInit(ctx.get(), nullptr, nullptr, nullptr,
                         static_cast<EVP_PKEY*>(key_.get())) != 1 ||
      EVP_DigestSign(ctx.get(), sig.data(), &len,
                     reinterpret_cast<const unsigned char*>(msg.data()), msg.size()) != 1 ||
      len != kSignatureBytes) {
    throw fdp::Error(fmt::format("signing {} version {} with {} failed", name, version, path_));
  }
  return sig;
}

ModuleVerifier ModuleVerifier::load(const std::string& path) {
  ModuleVerifier v;
  v.key_ = read_key(path, false, "--learner-key");
  v.path_ = path;
  return v;
}

bool ModuleVerifier::verify(const std::string& name, int32_t component, uint64_t version,
                            const std::string& bytes, const std::vector<uint8_t>& sig) const {
  if (sig.size() != kSignatureBytes) return false;
  const std::string msg = statement(name, component, version, bytes);
  Ctx ctx(EVP_MD_CTX_new(), EVP_MD_CTX_free);
  return ctx &&
         EVP_DigestVerifyInit(ctx.get(), nullptr, nullptr, nullptr,
                              static_cast<EVP_PKEY*>(key_.get())) == 1 &&
         EVP_DigestVerify(ctx.get(), sig.data(), sig.size(),
                          reinterpret_cast<const unsigned char*>(msg.data()), msg.size()) == 1;
}

}  // namespace fdp::transport
