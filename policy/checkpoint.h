#pragma once
// Checkpoint files (proto/fdp/checkpoint.proto): a header (format version, policy config,
// module table with sizes and content hashes) followed by one ModuleProto per module, so a
// reader can load a single module (an actor loads only its component) and skip the rest.
// Written atomically: temp file in the same directory, fsync, rename.
#include <torch/torch.h>

#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "fdp/checkpoint.pb.h"
#include "policy/named_tensors.h"

namespace fdp::policy::checkpoint {

inline constexpr uint32_t kFormatVersion = 1;

using policy::NamedTensors;

struct Module {
  std::string name;
  uint64_t arch_hash = 0;
  uint64_t param_version = 0;
  bool frozen = false;
  NamedTensors tensors;
};

struct Contents {
  pb::CheckpointHeader header;
  std::map<std::string, Module> modules;
  // The module or an error naming the file and the module.
  const Module& at(const std::string& name) const;
};

// `header` without module entries; they are filled here.
void write(const std::string& path, pb::CheckpointHeader header,
           const std::vector<Module>& modules);

// Reads the header and the modules in `only` (all when empty). Verifies every module read
// against its size and content hash. Errors name the file, the module and the reason.
Contents read(const std::string& path, const std::set<std::string>& only = {});
// The same for the modules `wanted` accepts (nothing required). Modules not wanted are skipped
// without being read.
Contents read(const std::string& path, const std::function<bool(const std::string&)>& wanted);

// One module as the bytes a checkpoint stores (a serialized ModuleProto), and back; parameter
// streaming sends the same bytes. decode_module's errors name `where`.
std::string encode_module(const Module& module);
Module decode_module(const std::string& bytes, const std::string& where);

// Plain float tensor <-> TensorProto.
void to_proto(const std::string& name, const torch::Tensor& t, pb::TensorProto* out);
torch::Tensor from_proto(const pb::TensorProto& proto, const std::string& where);

// Writes `bytes` to `path` atomically.
void write_file_atomically(const std::string& path, const std::string& bytes);

}  // namespace fdp::policy::checkpoint
