// ChunkAssembler with a verifier (a receiver started with the learner's public key) fed what a
// hostile peer on the domain could send: versions signed by another key, unsigned versions,
// genuine signatures with flipped bits or moved to another module, component or version,
// replays of versions already accepted, and forged headers, interleaved with genuine signed
// streams. Checked: every delivered module was signed by the trusted key for exactly that
// name, component, version and content, and no version at or below an accepted one is
// delivered again.
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <unistd.h>

#include <filesystem>
#include <map>
#include <set>
#include <tuple>

#include "common/error.h"
#include "tests/fuzz/fuzz_target.h"
#include "transport/module_signature.h"
#include "transport/parameter_stream.h"

namespace {

namespace tp = fdp::transport;
const char* kNames[] = {"router", "encoder", "component.0"};

void check(bool ok, const char* what) { fdp::fuzz::require(ok, "signed_chunks", what); }

// A fresh Ed25519 private key written as PEM to `path` (the signer and verifier load files).
void write_key(const std::string& path) {
  EVP_PKEY* key = EVP_PKEY_Q_keygen(nullptr, nullptr, "ED25519");
  check(key != nullptr, "EVP_PKEY_Q_keygen failed");
  FILE* f = std::fopen(path.c_str(), "w");
  check(f != nullptr, "cannot write a key file");
  check(PEM_write_PrivateKey(f, key, nullptr, nullptr, 0, nullptr, nullptr) == 1,
        "PEM_write_PrivateKey failed");
  std::fclose(f);
  EVP_PKEY_free(key);
}

struct Keys {
  tp::ModuleSigner trusted, attacker;
  tp::ModuleVerifier verifier;
};

const Keys& keys() {
  static const Keys k = [] {
    const auto dir =
        std::filesystem::temp_directory_path() / ("fdp_fuzz_signed_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    write_key((dir / "trusted.key").string());
    write_key((dir / "attacker.key").string());
    Keys out{tp::ModuleSigner::load((dir / "trusted.key").string()),
             tp::ModuleSigner::load((dir / "attacker.key").string()),
             tp::ModuleVerifier::load((dir / "trusted.key").string())};
    std::filesystem::remove_all(dir);
    return out;
  }();
  return k;
}

using Signed =
    std::tuple<std::string, int32_t, uint64_t, std::string>;  // name, comp, version, hash

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  fdp::fuzz::Bytes in{data, size};
  const auto& k = keys();
  tp::ChunkAssembler assembler(k.verifier);
  std::set<Signed> trusted;                              // what the trusted key really signed
  std::map<std::string, uint64_t> accepted;              // module -> highest accepted version
  std::vector<std::vector<tp::ParameterChunk>> history;  // earlier streams, for replays
  for (int op = 0; op < 32 && in.n > 0; ++op) {
    std::vector<tp::ParameterChunk> chunks;
    const uint8_t kind = in.byte() % 6;
    if (kind == 5 && !history.empty()) {
      chunks = history[in.byte() % history.size()];  // a replay, as sent before
    } else if (kind < 5) {
      const std::string bytes = in.text(120);
      const std::string name = kNames[in.byte() % 3];
      const int32_t component = name == "component.0" ? 0 : -1;
      const uint64_t version = in.byte() % 16;
      std::vector<uint8_t> sig;
      switch (kind) {
        case 0:  // genuine
          sig = k.trusted.sign(name, component, version, bytes);
          trusted.emplace(name, component, version, tp::hash_hex(bytes));
          break;
        case 1:  // another key
          sig = k.attacker.sign(name, component, version, bytes);
          break;
        case 2: {  // a genuine signature with one bit flipped
          sig = k.trusted.sign(name, component, version, bytes);
          sig[in.byte() % sig.size()] ^= uint8_t(1u << (in.byte() % 8));
          break;
        }
        case 3:  // a genuine signature of another version (moved)
          sig = k.trusted.sign(name, component, version + 1 + in.byte() % 4, bytes);
          break;
        default:  // unsigned, or raw signature bytes
          for (size_t i = in.byte() % 2 ? 0 : tp::kSignatureBytes; i > 0; --i)
            sig.push_back(in.byte());
          break;
      }
      chunks = tp::make_chunks(name, component, version, bytes, 1 + in.byte() % 48, sig);
      for (size_t i = 0; i + 1 < chunks.size(); ++i)
        if (in.byte() % 3 == 0) std::swap(chunks[i], chunks[i + 1]);
      history.push_back(chunks);
    } else {
      // A forged chunk with any header and signature.
      tp::ParameterChunk c;
      c.module_name = kNames[in.byte() % 3];
      c.component_index = static_cast<int32_t>(in.wide(4));
      c.version = in.byte();
      c.chunk_index = in.byte() % 4;
      c.chunk_count = in.byte() % 4;
      c.total_bytes = in.wide(2);
      const std::string d = in.text(64);
      c.data.assign(d.begin(), d.end());
      c.hash = in.text(20);
      for (size_t i = in.byte() % 2 ? 0 : tp::kSignatureBytes; i > 0; --i)
        c.signature.push_back(in.byte());
      chunks.push_back(std::move(c));
    }
    for (const auto& c : chunks) {
      auto m = assembler.add(c);
      if (!m) continue;
      const std::string hash = tp::hash_hex(m->bytes);
      check(hash == c.hash && m->bytes.size() == c.total_bytes, "delivered bytes differ");
      check(trusted.count({m->module_name, c.component_index, m->version, hash}) == 1,
            "delivered a version the trusted key did not sign");
      auto a = accepted.find(m->module_name);
      check(a == accepted.end() || m->version > a->second,
            "delivered a version at or below an accepted one (a replay)");
      if (in.byte() % 2) {
        assembler.accepted(m->module_name, m->version);
        accepted[m->module_name] = m->version;
      }
    }
  }
  return 0;
}

namespace fdp::fuzz {
std::vector<std::string> seeds() {
  // A genuine signed stream of "abcdef" (router v3), its replay, and one signed by the attacker.
  const std::string genuine =
      std::string("\x00\x06", 2) + "abcdef" + std::string("\x00\x03\x02\x00", 4);
  return {genuine + std::string("\x05\x00\x01", 3),
          genuine + std::string("\x01\x04wxyz\x01\x05\x03\x00", 10)};
}
}  // namespace fdp::fuzz
