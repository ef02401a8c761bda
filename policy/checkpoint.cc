#include "policy/checkpoint.h"

#include <fcntl.h>
#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "common/atomic_file.h"
#include "common/error.h"
#include "common/hash.h"

namespace fdp::policy::checkpoint {
namespace {

using google::protobuf::internal::WireFormatLite;
using google::protobuf::io::CodedInputStream;
using google::protobuf::io::CodedOutputStream;
using google::protobuf::io::StringOutputStream;

constexpr int kHeaderField = 1, kModuleField = 2;

}  // namespace

const Module& Contents::at(const std::string& name) const {
  auto it = modules.find(name);
  if (it == modules.end()) fail("checkpoint: module '{}' was not loaded", name);
  return it->second;
}

void to_proto(const std::string& name, const torch::Tensor& t, pb::TensorProto* out) {
  auto c = t.detach().to(torch::kFloat32).contiguous();
  out->set_name(name);
  for (auto s : c.sizes()) out->add_shape(s);
  out->set_data(c.data_ptr(), c.numel() * sizeof(float));
}

torch::Tensor from_proto(const pb::TensorProto& proto, const std::string& where) {
  std::vector<int64_t> shape(proto.shape().begin(), proto.shape().end());
  // The element count may not exceed what the data holds: a shape whose product overflows
  // would otherwise pass the size check and size the tensor by the wrapped value.
  const int64_t have = static_cast<int64_t>(proto.data().size() / sizeof(float));
  int64_t n = 1;
  for (auto s : shape) {
    if (s < 0) fail("{}: tensor '{}' has negative dimension {}", where, proto.name(), s);
    if (s != 0 && n > have / s) {
      fail("{}: tensor '{}' of shape {} needs more than the {} bytes it has", where, proto.name(),
           fmt::join(shape, "x"), proto.data().size());
    }
    n *= s;
  }
  if (static_cast<int64_t>(proto.data().size()) != n * int64_t(sizeof(float))) {
    fail("{}: tensor '{}' of shape {} needs {} bytes, has {}", where, proto.name(),
         fmt::join(shape, "x"), n * sizeof(float), proto.data().size());
  }
  auto t = torch::empty(shape, torch::kFloat32);
  // An empty tensor has no storage: memcpy from or to null is undefined even for 0 bytes.
  if (n > 0) std::memcpy(t.data_ptr(), proto.data().data(), proto.data().size());
  return t;
}

void write_file_atomically(const std::string& path, const std::string& bytes) {
  files::write_atomically(path, bytes, "checkpoint");
}

std::string encode_module(const Module& m) {
  pb::ModuleProto proto;
  proto.set_name(m.name);
  proto.set_arch_hash(m.arch_hash);
  proto.set_param_version(m.param_version);
  proto.set_frozen(m.frozen);
  for (const auto& [name, t] : m.tensors) to_proto(name, t, proto.add_tensors());
  std::string blob;
  proto.SerializeToString(&blob);
  return blob;
}

Module decode_module(const std::string& bytes, const std::string& where) {
  pb::ModuleProto proto;
  if (!proto.ParseFromString(bytes)) fail("{}: cannot parse the module", where);
  Module m;
  m.name = proto.name();
  m.arch_hash = proto.arch_hash();
  m.param_version = proto.param_version();
  m.frozen = proto.frozen();
  for (const auto& t : proto.tensors()) m.tensors.emplace_back(t.name(), from_proto(t, where));
  return m;
}

void write(const std::string& path, pb::CheckpointHeader header,
           const std::vector<Module>& modules) {
  header.set_format_version(kFormatVersion);
  header.clear_modules();
  std::vector<std::string> blobs;
  for (const auto& m : modules) {
    std::string blob = encode_module(m);
    auto* e = header.add_modules();
    e->set_name(m.name);
    e->set_size(blob.size());
    e->set_content_hash(fnv1a64(blob));
    e->set_arch_hash(m.arch_hash);
    blobs.push_back(std::move(blob));
  }
  // Serialise as a Checkpoint message by hand so module bytes are the hashed ones.
  std::string out;
  {
    StringOutputStream sos(&out);
    CodedOutputStream cos(&sos);
    std::string hb;
    header.SerializeToString(&hb);
    WireFormatLite::WriteBytes(kHeaderField, hb, &cos);
    for (const auto& b : blobs) WireFormatLite::WriteBytes(kModuleField, b, &cos);
  }
  write_file_atomically(path, out);
}

Contents read(const std::string& path, const std::set<std::string>& only) {
  auto out = read(path, [&](const std::string& name) { return only.empty() || only.count(name); });
  for (const auto& name : only) {
    if (!out.modules.count(name)) fail("checkpoint {}: module '{}' missing", path, name);
  }
  return out;
}

Contents read(const std::string& path, const std::function<bool(const std::string&)>& wanted) {
  // Streamed from the file, not read whole: a module not wanted is skipped with a seek, so an
  // actor reads its component's bytes and a server none of the training state.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) fail("checkpoint {}: cannot open: {}", path, std::strerror(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) fail("checkpoint {}: cannot stat: {}", path, std::strerror(errno));
  const auto file_size = static_cast<size_t>(st.st_size);
  if (file_size > static_cast<size_t>(INT32_MAX))
    fail("checkpoint {}: {} bytes, more than the format's 2 GiB", path, file_size);
  google::protobuf::io::FileInputStream file(fd);
  CodedInputStream in(&file);
  in.SetTotalBytesLimit(INT32_MAX);
  Contents out;
  bool have_header = false;
  size_t next_module = 0;
  while (true) {
    const uint32_t tag = in.ReadTag();
    if (tag == 0) break;
    const int field = WireFormatLite::GetTagFieldNumber(tag);
    uint32_t len = 0;
    if (WireFormatLite::GetTagWireType(tag) != WireFormatLite::WIRETYPE_LENGTH_DELIMITED ||
        !in.ReadVarint32(&len)) {
      fail("checkpoint {}: not a checkpoint file (bad record at byte {})", path,
           in.CurrentPosition());
    }
    const int at = in.CurrentPosition();
    if (field == kHeaderField) {
      std::string hb;
      if (!in.ReadString(&hb, len) || !out.header.ParseFromString(hb)) {
        fail(
            "checkpoint {}: header truncated or corrupt ({} bytes declared at byte {}, file has "
            "{})",
            path, len, at, file_size);
      }
      if (out.header.format_version() != kFormatVersion) {
        fail("checkpoint {}: format version {}, this build reads {}", path,
             out.header.format_version(), kFormatVersion);
      }
      have_header = true;
    } else if (field == kModuleField) {
      if (!have_header) fail("checkpoint {}: module before header", path);
      if (next_module >= size_t(out.header.modules_size())) {
        fail("checkpoint {}: more modules than the header's {}", path, out.header.modules_size());
      }
      const auto& entry = out.header.modules(next_module++);
      if (len != entry.size()) {
        fail("checkpoint {}, module '{}': {} bytes, header says {}", path, entry.name(), len,
             entry.size());
      }
      if (size_t(at) + len > file_size) {
        fail(
            "checkpoint {}, module '{}': truncated ({} bytes expected at byte {}, file ends at {})",
            path, entry.name(), len, at, file_size);
      }
      if (!wanted(entry.name())) {
        if (!in.Skip(static_cast<int>(len))) fail("checkpoint {}: truncated at byte {}", path, at);
        continue;
      }
      std::string blob;
      if (!in.ReadString(&blob, len))
        fail("checkpoint {}, module '{}': truncated at byte {}", path, entry.name(), at);
      if (fnv1a64(blob) != entry.content_hash()) {
        fail(
            "checkpoint {}, module '{}': content hash {:016x} does not match header {:016x} "
            "(corrupt)",
            path, entry.name(), fnv1a64(blob), entry.content_hash());
      }
      Module m = decode_module(blob, fmt::format("checkpoint {}, module '{}'", path, entry.name()));
      out.modules.emplace(m.name, std::move(m));
    } else {
      if (!in.Skip(static_cast<int>(len))) fail("checkpoint {}: truncated at byte {}", path, at);
    }
  }
  if (!have_header) fail("checkpoint {}: no header (empty or not a checkpoint)", path);
  if (next_module < size_t(out.header.modules_size())) {
    fail("checkpoint {}: truncated: module '{}' missing ({} of {} modules present)", path,
         out.header.modules(next_module).name(), next_module, out.header.modules_size());
  }
  return out;
}

}  // namespace fdp::policy::checkpoint
