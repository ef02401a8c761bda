#pragma once
// Demonstration datasets in the robomimic / LIBERO HDF5 layout:
//
//   /data                      attrs: total (int), env_args (JSON string)
//   /data/demo_<i>             attrs: num_samples, task, strategy, seed, task_id
//   /data/demo_<i>/obs/<key>   [T, ...]  float64 low-dim keys, uint8 images [T, H, W, 3]
//   /data/demo_<i>/actions     [T, A]    float64
//   /data/demo_<i>/rewards     [T]       float64
//   /data/demo_<i>/dones       [T]       uint8 (1 at the last step)
//   /data/demo_<i>/states      [T, S]    float64 (simulator state before action t)
//   /mask/train, /mask/valid   fixed-length strings naming demos
//   /                          attr env_args (JSON string, same as /data's)
//
// DatasetWriter writes to a temporary file beside the target and renames it into place on
// commit(), so a reader never sees a half-written file. DatasetReader reads our files and
// robomimic/LIBERO files as they are (any float type, any demo order, missing optional parts)
// and rejects truncated or inconsistent ones with the file, the group and the reason.
#include <chrono>
#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace fdp::data {

// A dense array; shape[0] is time. Float data is held as double whatever the file's type.
struct Array {
  enum class Dtype { kFloat64, kFloat32, kUint8 };
  Dtype dtype = Dtype::kFloat64;  // storage type in the file
  std::vector<size_t> shape;
  std::vector<double> f;    // values when dtype is a float type
  std::vector<uint8_t> u8;  // values when dtype is kUint8

  size_t rows() const { return shape.empty() ? 0 : shape[0]; }
  size_t row_size() const { return row_size(shape); }
  static size_t row_size(const std::vector<size_t>& shape);  // elements per row of that shape
  static Array float64(std::vector<size_t> shape, std::vector<double> values);
  static Array bytes(std::vector<size_t> shape, std::vector<uint8_t> values);
};

struct Demo {
  std::string name;  // "demo_3" (set by the reader; the writer numbers demos itself)
  // Per-demo attributes (empty / -1 when a foreign file lacks them).
  std::string task, strategy;
  int64_t seed = -1;
  int task_id = -1;
  std::vector<std::pair<std::string, Array>> obs;  // key -> [T, ...]
  Array actions, rewards, dones, states;

  size_t num_samples() const { return actions.rows(); }
  const Array* find_obs(const std::string& key) const;
};

class DatasetWriter {
 public:
  DatasetWriter(std::string path, std::string env_args_json);
  ~DatasetWriter();  // without commit(): the temporary file is removed
  DatasetWriter(const DatasetWriter&) = delete;
  DatasetWriter& operator=(const DatasetWriter&) = delete;

  // Appends data/demo_<count>. Throws InputError if its arrays disagree on T.
  void add(const Demo& demo);
  // Writes masks (a seeded shuffle puts round(valid_fraction * n) demos, at least one when
  // n >= 2 and valid_fraction > 0, in mask/valid), closes and renames into place.
  void commit(double valid_fraction = 0.1, uint64_t split_seed = 0);
  int count() const { return count_; }

 private:
  std::string path_, tmp_path_, env_args_;
  int64_t file_ = -1;
  int64_t data_group_ = -1;
  int count_ = 0;
  uint64_t total_ = 0;
  bool committed_ = false;
};

struct DemoInfo {
  std::string name;
  size_t num_samples = 0;
  std::map<std::string, std::vector<size_t>> obs_shapes;
  std::vector<size_t> action_shape;
};

// What the child of DatasetReader::Isolation::kCheckInChild may take: past either it is killed
// and the file refused. Its resident set is counted as growth over the parent's at the fork.
struct CheckLimits {
  std::chrono::seconds timeout{120};
  int64_t memory_bytes = int64_t(1) << 30;
};

class DatasetReader {
 public:
  // How a file is opened. kCheckInChild (the default): before this process calls libhdf5 on
  // it, a throw-away child process (common/isolated.h) opens it and reads every part this
  // reader can read (every array entire below kWholeCheckBytes on disk, above it every
  // attribute, mask and low-dim array and the first and last row of each image array); a file that
  // crashes or hangs libhdf5 there (a corrupt object header overflows its heap: found by
  // fuzzing, tests/fuzz/crashes/dataset_reader) is refused by name, and a file the child
  // refuses gets the child's own named error; a child past its CheckLimits (by default 1 GiB: it
  // holds one demo's low-dim arrays and at most kCheckSlabBytes of image rows at a time; a 20 KB
  // file made libhdf5 write 3 GiB) is killed and the file refused.
  // kInProcess: this process only (the child's own open).
  enum class Isolation { kCheckInChild, kInProcess };
  static constexpr uint64_t kWholeCheckBytes = uint64_t(256) << 20;
  static constexpr size_t kCheckSlabBytes = size_t(64) << 20;  // image rows read at once

  // Opens and validates the structure (shapes and attributes; no bulk data read).
  explicit DatasetReader(std::string path, Isolation isolation = Isolation::kCheckInChild,
                         CheckLimits limits = {});
  // The same for a file held in memory (an HDF5 file image: received, or a fuzzer's input);
  // `name` stands for the path in errors. The bytes are copied.
  DatasetReader(std::string name, const void* image, size_t size,
                Isolation isolation = Isolation::kCheckInChild, CheckLimits limits = {});
  ~DatasetReader();
  DatasetReader(const DatasetReader&) = delete;
  DatasetReader& operator=(const DatasetReader&) = delete;

  const std::string& path() const { return path_; }
  // Demo names sorted by their numeric suffix (demo_2 before demo_10).
  const std::vector<std::string>& demos() const { return demo_names_; }
  const DemoInfo& info(const std::string& demo) const;
  bool has_mask(const std::string& name) const;
  std::vector<std::string> mask(const std::string& name) const;  // throws if absent
  std::string env_args() const;                                  // "" if the file has none
  // One demo's attributes only (task, strategy, seed, task_id; no arrays are read).
  Demo attributes(const std::string& demo) const;
  // Reads one demo; obs_keys empty = every key.
  Demo read(const std::string& demo, const std::vector<std::string>& obs_keys = {}) const;
  // Rows [first, first + count) of the uint8 obs/<key> of one demo (images: count x H x W x C
  // bytes), read as a hyperslab: a whole image sequence is never loaded for a few frames.
  std::vector<uint8_t> read_rows_u8(const std::string& demo, const std::string& key, size_t first,
                                    size_t count) const;
  // Reads every part of the file and discards it, throwing the first error: what the checking
  // child of kCheckInChild does: the env_args, masks, attributes and low-dim arrays entire, and
  // of every image array, whole: every row (kCheckSlabBytes at a time); else its first and last.
  void read_everything(bool whole) const;

 private:
  // Indexes the demos and checks the structure; closes the file when it throws, as the
  // destructor of a half-constructed reader never runs.
  void index();
  void index_demos();
  Demo read_keys(const std::string& demo, const std::vector<std::string>& obs_keys) const;

  std::string path_;
  int64_t file_ = -1;
  std::vector<std::string> demo_names_;
  std::map<std::string, DemoInfo> infos_;
};

}  // namespace fdp::data
