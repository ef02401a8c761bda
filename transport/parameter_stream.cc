#include "transport/parameter_stream.h"

#include <fmt/format.h>

#include <algorithm>

#include "common/error.h"
#include "common/hash.h"

namespace fdp::transport {

std::string hash_hex(const std::string& bytes) { return fmt::format("{:016x}", fnv1a64(bytes)); }

std::vector<ParameterChunk> make_chunks(const std::string& module_name, int32_t component_index,
                                        uint64_t version, const std::string& bytes,
                                        size_t chunk_bytes, const std::vector<uint8_t>& signature) {
  FDP_ASSERT(chunk_bytes > 0, "chunk size must be positive");
  const size_t count = std::max<size_t>(1, (bytes.size() + chunk_bytes - 1) / chunk_bytes);
  const std::string hash = hash_hex(bytes);
  std::vector<ParameterChunk> out(count);
  for (size_t i = 0; i < count; ++i) {
    auto& c = out[i];
    c.module_name = module_name;
    c.component_index = component_index;
    c.version = version;
    c.chunk_index = static_cast<uint32_t>(i);
    c.chunk_count = static_cast<uint32_t>(count);
    c.total_bytes = bytes.size();
    c.hash = hash;
    c.signature = signature;
    const size_t begin = std::min(bytes.size(), i * chunk_bytes);
    const size_t end = std::min(bytes.size(), begin + chunk_bytes);
    c.data.assign(bytes.begin() + begin, bytes.begin() + end);
  }
  return out;
}

std::optional<AssembledModule> ChunkAssembler::add(const ParameterChunk& c, std::string* error) {
  auto reject = [&](std::string why) -> std::optional<AssembledModule> {
    if (error) *error = fmt::format("module '{}' version {}: {}", c.module_name, c.version, why);
    return std::nullopt;
  };
  if (c.chunk_count == 0 || c.chunk_index >= c.chunk_count) {
    return reject(fmt::format("chunk {} of {}", c.chunk_index, c.chunk_count));
  }
  if (c.chunk_count > kMaxChunkCount) {
    return reject(
        fmt::format("{} chunks announced, at most {} taken", c.chunk_count, kMaxChunkCount));
  }
  if (c.total_bytes > kMaxModuleBytes) {
    return reject(
        fmt::format("{} bytes announced, at most {} taken", c.total_bytes, kMaxModuleBytes));
  }
  if (c.signature.size() > kSignatureBytes) {
    return reject(
        fmt::format("a {}-byte signature, at most {}", c.signature.size(), kSignatureBytes));
  }
  if (c.data.size() > c.total_bytes) {
    return reject(fmt::format("chunk {} holds {} bytes, more than the {} announced in all",
                              c.chunk_index, c.data.size(), c.total_bytes));
  }
  if (auto d = accepted_.find(c.module_name); d != accepted_.end() && c.version <= d->second) {
    return reject(fmt::format("not newer than the accepted version {}", d->second));
  }
  auto it = partial_.find(c.module_name);
  if (it != partial_.end()) {
    const auto& f = it->second.first;
    if (c.version < f.version)
      return reject(fmt::format("older than version {} in progress", f.version));
    if (c.version > f.version) {
      partial_.erase(it);  // a newer version supersedes the partial one
      it = partial_.end();
    } else if (c.chunk_count != f.chunk_count || c.total_bytes != f.total_bytes ||
               c.hash != f.hash || c.component_index != f.component_index ||
               c.signature != f.signature) {
      partial_.erase(it);
      return reject(
          "chunks disagree on count, size, hash, component or signature; version discarded");
    }
  }
  if (it == partial_.end()) {
    Partial p;
    p.first = c;
    p.first.data.clear();
    p.parts.resize(c.chunk_count);
    p.have.resize(c.chunk_count, false);
    it = partial_.emplace(c.module_name, std::move(p)).first;
  }
  auto& p = it->second;
  if (p.have[c.chunk_index]) return reject(fmt::format("duplicate chunk {}", c.chunk_index));
  if (p.bytes + c.data.size() > p.first.total_bytes) {
    const auto total = p.first.total_bytes;
    partial_.erase(it);
    return reject(
        fmt::format("chunks carry more than the {} bytes announced; version discarded", total));
  }
  p.parts[c.chunk_index].assign(c.data.begin(), c.data.end());
  p.have[c.chunk_index] = true;
  p.bytes += c.data.size();
  ++p.received;
  if (p.received < p.parts.size()) return std::nullopt;

  AssembledModule m;
  m.module_name = p.first.module_name;
  m.component_index = p.first.component_index;
  m.version = p.first.version;
  for (const auto& part : p.parts) m.bytes += part;
  const auto meta = p.first;
  partial_.erase(it);
  if (m.bytes.size() != meta.total_bytes) {
    return reject(fmt::format("assembled {} bytes, the chunks announced {}", m.bytes.size(),
                              meta.total_bytes));
  }
  if (hash_hex(m.bytes) != meta.hash) {
    return reject(fmt::format("hash {} does not match the announced {} (corrupt)",
                              hash_hex(m.bytes), meta.hash));
  }
  if (verifier_) {
    if (meta.signature.empty()) {
      return reject(fmt::format("unsigned; this receiver takes only versions signed by {}",
                                verifier_->key_path()));
    }
    if (!verifier_->verify(m.module_name, m.component_index, m.version, m.bytes, meta.signature)) {
      return reject(fmt::format("the signature does not verify with {} (forged or re-labelled)",
                                verifier_->key_path()));
    }
  }
  return m;
}

void ChunkAssembler::accepted(const std::string& module, uint64_t version) {
  auto& v = accepted_[module];
  v = std::max(v, version);
}

}  // namespace fdp::transport
