#include "data/provenance.h"

#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/wire_format_lite.h>

#include <algorithm>
#include <fstream>

#include "common/error.h"
#include "common/log.h"
#include "data/dataset.h"

namespace fdp::data {

TrainingSeeds::Entry& TrainingSeeds::entry(const std::string& task, int task_id,
                                           const std::string& dataset) {
  for (auto& e : entries_)
    if (e.task == task && e.dataset == dataset) return e;
  entries_.push_back({task, dataset, task_id, {}});
  return entries_.back();
}

TrainingSeeds TrainingSeeds::of_datasets(const std::vector<std::string>& files) {
  TrainingSeeds out;
  for (const auto& f : files) {
    DatasetReader reader(f);
    for (const auto& name : reader.demos()) {
      const Demo d = reader.attributes(name);
      if (d.task.empty() || d.seed < 0) {  // a foreign (robomimic, LIBERO) file
        ++out.unrecorded_;
        continue;
      }
      out.entry(d.task, d.task_id, f).seeds.insert(static_cast<uint64_t>(d.seed));
    }
    out.sources_.push_back(f);
  }
  return out;
}

TrainingSeeds TrainingSeeds::of_proto(const std::vector<pb::DemoProvenance>& p,
                                      const std::string& source) {
  TrainingSeeds out;
  for (const auto& d : p) {
    auto& e = out.entry(d.task(), d.task_id(), d.dataset());
    e.seeds.insert(d.seeds().begin(), d.seeds().end());
  }
  if (!p.empty()) out.sources_.push_back(source);
  return out;
}

TrainingSeeds TrainingSeeds::of_checkpoint(const std::string& path) {
  namespace io = google::protobuf::io;
  using google::protobuf::internal::WireFormatLite;
  std::ifstream f(path, std::ios::binary);
  if (!f) fail("checkpoint {}: cannot open", path);
  // The header is the file's first record (policy/checkpoint.h) and small (config, module
  // table, seeds): read no further than it can reach.
  constexpr size_t kMaxHeader = 16u << 20;
  std::string head(kMaxHeader, '\0');
  f.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<size_t>(f.gcount()));
  io::CodedInputStream in(reinterpret_cast<const uint8_t*>(head.data()),
                          static_cast<int>(head.size()));
  uint32_t len = 0;
  const uint32_t tag = in.ReadTag();
  pb::CheckpointHeader header;
  std::string bytes;
  if (WireFormatLite::GetTagFieldNumber(tag) != 1 ||
      WireFormatLite::GetTagWireType(tag) != WireFormatLite::WIRETYPE_LENGTH_DELIMITED ||
      !in.ReadVarint32(&len) || len > kMaxHeader || !in.ReadString(&bytes, static_cast<int>(len)) ||
      !header.ParseFromString(bytes)) {
    fail("checkpoint {}: no readable header (not a checkpoint, or truncated)", path);
  }
  return of_proto({header.training_demos().begin(), header.training_demos().end()}, path);
}

TrainingSeeds TrainingSeeds::of_files(const std::vector<std::string>& files) {
  TrainingSeeds out;
  for (const auto& f : files) {
    const auto dot = f.rfind('.');
    const std::string ext = dot == std::string::npos ? "" : f.substr(dot);
    out.merge(ext == ".hdf5" || ext == ".h5" ? of_datasets({f}) : of_checkpoint(f));
  }
  return out;
}

void TrainingSeeds::merge(const TrainingSeeds& other) {
  for (const auto& e : other.entries_)
    entry(e.task, e.task_id, e.dataset).seeds.insert(e.seeds.begin(), e.seeds.end());
  unrecorded_ += other.unrecorded_;
  for (const auto& s : other.sources_)
    if (std::find(sources_.begin(), sources_.end(), s) == sources_.end()) sources_.push_back(s);
}

std::vector<uint64_t> TrainingSeeds::overlap(const std::string& task,
                                             const std::vector<uint64_t>& seeds) const {
  std::vector<uint64_t> out;
  for (const auto s : seeds) {
    for (const auto& e : entries_) {
      if (e.task == task && e.seeds.count(s)) {
        out.push_back(s);
        break;
      }
    }
  }
  return out;
}

size_t TrainingSeeds::demos() const {
  size_t n = 0;
  for (const auto& e : entries_) n += e.seeds.size();
  return n;
}

std::set<int> TrainingSeeds::task_ids() const {
  std::set<int> out;
  for (const auto& e : entries_)
    if (e.task_id >= 0) out.insert(e.task_id);
  return out;
}

std::vector<pb::DemoProvenance> TrainingSeeds::to_proto() const {
  std::vector<pb::DemoProvenance> out;
  for (const auto& e : entries_) {
    pb::DemoProvenance p;
    p.set_task(e.task);
    p.set_task_id(e.task_id);
    p.set_dataset(e.dataset);
    for (const auto s : e.seeds) p.add_seeds(s);
    out.push_back(std::move(p));
  }
  return out;
}

size_t SeedCheck::overlapping() const {
  size_t n = 0;
  for (const auto& [task, seeds] : overlap) n += seeds.size();
  return n;
}

std::string SeedCheck::summary() const {
  if (!known) {
    return "unchecked: no training provenance given (--trained-on, or a checkpoint that records "
           "its datasets), so these seeds may be ones the policy was trained on";
  }
  const auto from = fmt::format("{}", fmt::join(sources, ", "));
  if (overlapping() == 0) return fmt::format("held-out: no evaluated seed is in {}", from);
  std::string which;
  for (const auto& [task, seeds] : overlap) {
    if (seeds.empty()) continue;
    which += fmt::format("{}{} ({} seeds, first {})", which.empty() ? "" : "; ", task, seeds.size(),
                         seeds.front());
  }
  return fmt::format(
      "OVERLAP: {} evaluated episodes start from initial states the policy was trained on ({}; "
      "from {}): these rates are not held-out success rates",
      overlapping(), which, from);
}

SeedCheck check_seeds(const TrainingSeeds& seen,
                      const std::map<std::string, std::vector<uint64_t>>& evaluated) {
  SeedCheck c;
  c.known = seen.known();
  c.sources = seen.sources();
  for (const auto& [task, seeds] : evaluated) {
    auto o = seen.overlap(task, seeds);
    if (!o.empty()) c.overlap[task] = std::move(o);
  }
  return c;
}

void warn_unless_held_out(const SeedCheck& check) {
  if (check.overlapping() > 0) {
    log::get("eval")->warn("{}", check.summary());
  } else if (!check.known) {
    log::get("eval")->warn("initial states {}", check.summary());
  }
}

}  // namespace fdp::data
