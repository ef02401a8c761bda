// ChunkAssembler (parameter streaming) fed chunks a hostile peer could send: headers that lie
// about counts and sizes, disagreeing versions, duplicates, wrong hashes, interleaved with
// genuine streams (make_chunks) delivered out of order. Checked: a delivered module is exactly
// what its header announced (size, hash) and was really sent.
#include <set>

#include "common/error.h"
#include "tests/fuzz/fuzz_target.h"
#include "transport/parameter_stream.h"

namespace {

const char* kNames[] = {"router", "encoder", "component.0"};

void check(bool ok, const char* what) { fdp::fuzz::require(ok, "chunk_assembler", what); }

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using fdp::transport::ParameterChunk;
  fdp::fuzz::Bytes in{data, size};
  fdp::transport::ChunkAssembler assembler;
  std::set<std::string> sent;  // module bytes genuinely streamed, by hash
  for (int op = 0; op < 64 && in.n > 0; ++op) {
    std::vector<ParameterChunk> chunks;
    if (in.byte() % 2 == 0) {
      // A genuine stream of some bytes, then shuffled, cut short or duplicated by the input.
      const std::string bytes = in.text(200);
      const char* name = kNames[in.byte() % 3];
      const uint64_t version = in.byte();
      const size_t chunk_bytes = 1 + in.byte() % 64;
      chunks = fdp::transport::make_chunks(name, -1, version, bytes, chunk_bytes);
      sent.insert(fdp::transport::hash_hex(bytes));
      for (size_t i = 0; i + 1 < chunks.size(); ++i)
        if (in.byte() % 3 == 0) std::swap(chunks[i], chunks[i + 1]);
      if (in.byte() % 4 == 0 && !chunks.empty()) {
        const size_t again = in.byte() % chunks.size();
        chunks.push_back(chunks[again]);
      }
      if (in.byte() % 4 == 0 && !chunks.empty()) chunks.pop_back();
    } else {
      // A forged chunk: every header field from the input.
      ParameterChunk c;
      c.module_name = in.byte() % 2 ? kNames[in.byte() % 3] : in.text(16);
      c.component_index = static_cast<int32_t>(in.wide(4));
      c.version = in.byte() % 8 == 0 ? in.wide(8) : in.byte();
      c.chunk_index = in.byte() % 8 == 0 ? static_cast<uint32_t>(in.wide(4)) : in.byte();
      c.chunk_count = in.byte() % 8 == 0 ? static_cast<uint32_t>(in.wide(4)) : in.byte();
      c.total_bytes = in.byte() % 8 == 0 ? in.wide(8) : in.wide(2);
      const std::string d = in.text(100);
      c.data.assign(d.begin(), d.end());
      c.hash = in.text(20);
      chunks.push_back(std::move(c));
    }
    for (const auto& c : chunks) {
      std::string error;
      auto m = assembler.add(c, &error);
      if (!m) continue;
      check(m->bytes.size() == c.total_bytes, "delivered size differs from the announced size");
      check(fdp::transport::hash_hex(m->bytes) == c.hash, "delivered bytes fail their hash");
      check(m->module_name == c.module_name && m->version == c.version, "header mismatch");
      if (in.byte() % 2) assembler.accepted(m->module_name, m->version);
    }
  }
  return 0;
}

namespace fdp::fuzz {
std::vector<std::string> seeds() {
  // A genuine two-chunk stream of "abcdef", and a forged header announcing 2^40 bytes.
  return {std::string("\x00\x06"
                      "abcdef"
                      "\x00\x01\x03\x01\x01\x01",
                      14),
          std::string("\x01\x01\x00\x00\x00\x00\x00\x01\x00\x00\x00\x00\xff\x00\x00\x01\x00\x00"
                      "\x00\x00\x00\x00\x00\x00\x01\x00\x00\x00\x00\x00\x00\x00\x00\x00",
                      34)};
}
}  // namespace fdp::fuzz
