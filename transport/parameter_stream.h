#pragma once
// Parameter streaming over ParameterChunk: a module's bytes (a serialized checkpoint module)
// cut into chunks that carry the module name, version, position, total size and the FNV-1a
// hash of the whole, and reassembled on the other side. A version is delivered only when every
// chunk arrived and the hash matches; anything else is discarded with a reason, so a receiver
// never applies a partial or corrupt version.
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "transport/messages.h"
#include "transport/module_signature.h"

namespace fdp::transport {

inline constexpr size_t kDefaultChunkBytes = 60 * 1024;
// Bounds on what a chunk header may announce, checked before anything is allocated: a hostile or
// broken sender cannot make a receiver reserve more than this for one version.
inline constexpr uint64_t kMaxModuleBytes = uint64_t(1) << 30;  // 1 GiB
inline constexpr uint32_t kMaxChunkCount = 1 << 16;

// `signature` (module_signature.h; empty: unsigned) goes into every chunk.
std::vector<ParameterChunk> make_chunks(const std::string& module_name, int32_t component_index,
                                        uint64_t version, const std::string& bytes,
                                        size_t chunk_bytes = kDefaultChunkBytes,
                                        const std::vector<uint8_t>& signature = {});

std::string hash_hex(const std::string& bytes);

struct AssembledModule {
  std::string module_name;
  int32_t component_index = -1;
  uint64_t version = 0;
  std::string bytes;
};

// Reassembles chunks per module. Not thread-safe.
class ChunkAssembler {
 public:
  ChunkAssembler() = default;
  // Only versions signed by the key of `verifier` are delivered: unsigned ones and ones whose
  // signature does not verify are dropped with a reason.
  explicit ChunkAssembler(ModuleVerifier verifier) : verifier_(std::move(verifier)) {}

  // Adds a chunk. Returns the module once its version is complete and verified (size, hash). A
  // chunk that cannot belong to a consistent version (counts or sizes beyond the bounds above or
  // beyond what its header announced, disagreeing headers, duplicates, versions not newer than
  // the accepted one) is dropped; *error (when given) then says why.
  std::optional<AssembledModule> add(const ParameterChunk& chunk, std::string* error = nullptr);
  // The receiver validated and took `version` of `module`: older and equal versions are refused
  // from now on. Versions a receiver refused (wrong shapes, say) are not recorded, so one bad
  // version cannot lock out the good ones that follow it.
  void accepted(const std::string& module, uint64_t version);
  // Versions in progress (partial), for diagnostics.
  size_t pending() const { return partial_.size(); }

 private:
  struct Partial {
    ParameterChunk first;  // metadata (data cleared)
    std::vector<std::string> parts;
    std::vector<bool> have;
    size_t received = 0;
    uint64_t bytes = 0;
  };
  std::map<std::string, Partial> partial_;    // by module name: one version at a time
  std::map<std::string, uint64_t> accepted_;  // newest version a receiver took, per module
  std::optional<ModuleVerifier> verifier_;
};

}  // namespace fdp::transport
