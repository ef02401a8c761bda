#pragma once
// Which initial states a policy was trained on, and whether an evaluation replays any of them.
//
// Every episode of the suite is identified by (task, seed). Collection and evaluation draw from
// disjoint seed ranges by default (kFirstCollectSeed, kFirstEvalSeed), datasets record each
// demo's seed, and a checkpoint records the (task, seeds) of every dataset it was trained on
// (CheckpointHeader.training_demos), so every evaluator can check that its seeds are held out.
//
//   auto seen = fdp::data::TrainingSeeds::of_checkpoint("fdp.pb");  // header only, no LibTorch
//   auto clash = seen.overlap("push", eval_seeds);                   // seeds trained on
#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "fdp/checkpoint.pb.h"

namespace fdp::data {

// Episode k of a collection uses seed kFirstCollectSeed + k, episode k of an evaluation
// kFirstEvalSeed + k, unless --seed says otherwise: a collection of under a million demos per
// task never reaches the evaluation range.
inline constexpr uint64_t kFirstCollectSeed = 0;
inline constexpr uint64_t kFirstEvalSeed = 1'000'000;

class TrainingSeeds {
 public:
  // Seeds of every demo in the datasets (all splits), read from the demos' attributes. Demos
  // without task and seed attributes (foreign files) are counted in unrecorded().
  static TrainingSeeds of_datasets(const std::vector<std::string>& files);
  // The provenance a checkpoint header records (reads the header only).
  static TrainingSeeds of_checkpoint(const std::string& path);
  // Comma-free list of files: datasets (.hdf5, .h5) and checkpoints (anything else).
  static TrainingSeeds of_files(const std::vector<std::string>& files);
  static TrainingSeeds of_proto(const std::vector<pb::DemoProvenance>& demos,
                                const std::string& source);

  void merge(const TrainingSeeds& other);
  // Whether anything is known: an empty set can't tell held-out seeds from trained ones.
  bool known() const { return !sources_.empty(); }
  const std::vector<std::string>& sources() const { return sources_; }
  // The seeds of `seeds` that task `task` was trained on.
  std::vector<uint64_t> overlap(const std::string& task, const std::vector<uint64_t>& seeds) const;
  size_t demos() const;
  std::set<int> task_ids() const;
  size_t unrecorded() const { return unrecorded_; }
  // One entry per (task, dataset), for CheckpointHeader.training_demos.
  std::vector<pb::DemoProvenance> to_proto() const;

 private:
  struct Entry {
    std::string task, dataset;
    int task_id = -1;
    std::set<uint64_t> seeds;
  };
  std::vector<Entry> entries_;
  std::vector<std::string> sources_;
  size_t unrecorded_ = 0;
  Entry& entry(const std::string& task, int task_id, const std::string& dataset);
};

// The seed check of one evaluation, as every evaluator reports it.
struct SeedCheck {
  bool known = false;  // provenance was available
  std::vector<std::string> sources;
  std::map<std::string, std::vector<uint64_t>> overlap;  // task -> evaluated seeds trained on
  size_t overlapping() const;
  // "held-out", "OVERLAP" or "unchecked", with what it was checked against.
  std::string summary() const;
};
SeedCheck check_seeds(const TrainingSeeds& seen,
                      const std::map<std::string, std::vector<uint64_t>>& evaluated);
// Logs (logger "eval") loudly when evaluated seeds were trained on, or when nobody can tell.
void warn_unless_held_out(const SeedCheck& check);

}  // namespace fdp::data
