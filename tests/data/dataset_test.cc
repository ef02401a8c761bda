// HDF5 datasets: our writer round-trips, writes atomically, rejects inconsistent demos; the
// reader reads files written by an independent h5py script as they are and rejects truncated
// or inconsistent files with the file, the group and the reason.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>

#include "common/error.h"
#include "common/isolated.h"
#include "common/process_info.h"
#include "data/dataset.h"

namespace fdp::data {
namespace {
namespace fs = std::filesystem;

class TempDir {
 public:
  TempDir()
      : path_(fs::temp_directory_path() /
              ("fdp_data_" + std::to_string(::getpid()) + "_" + std::to_string(counter_++))) {
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  size_t entries() const {
    return std::distance(fs::directory_iterator(path_), fs::directory_iterator());
  }

 private:
  static inline int counter_ = 0;
  fs::path path_;
};

Demo make_demo(int T, int salt) {
  Demo d;
  d.task = "push";
  d.strategy = salt % 2 ? "around-left" : "around-right";
  d.seed = 1000 + salt;
  d.task_id = 1;
  std::vector<double> pos, act, st;
  std::vector<uint8_t> img;
  for (int t = 0; t < T; ++t) {
    for (int j = 0; j < 3; ++j) pos.push_back(salt + t * 0.1 + j * 1e-7 + 1.0 / 3.0);
    for (int j = 0; j < 4; ++j) act.push_back(-salt - t - j * 0.25);
    for (int j = 0; j < 5; ++j) st.push_back(t * 5 + j + salt * 1e-9);
    for (int j = 0; j < 4 * 2 * 3; ++j) img.push_back(static_cast<uint8_t>(t * 7 + j + salt));
  }
  d.obs.emplace_back("hand_pos", Array::float64({size_t(T), 3}, pos));
  d.obs.emplace_back("agentview_image", Array::bytes({size_t(T), 4, 2, 3}, img));
  d.actions = Array::float64({size_t(T), 4}, act);
  std::vector<double> rew(T, 0.0);
  rew.back() = 1;
  std::vector<uint8_t> dones(T, 0);
  dones.back() = 1;
  d.rewards = Array::float64({size_t(T)}, rew);
  d.dones = Array::bytes({size_t(T)}, dones);
  d.states = Array::float64({size_t(T), 5}, st);
  return d;
}

void expect_error(const std::function<void()>& f, const std::vector<std::string>& fragments) {
  try {
    f();
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    for (const auto& s : fragments)
      EXPECT_NE(std::string(e.what()).find(s), std::string::npos)
          << e.what() << "\n  missing: " << s;
  }
}

// A committed dataset of `demos` demos of make_demo, the i-th `first_length + i` steps long.
void write_demos(const std::string& path, const std::string& env_args, int demos, int first_length,
                 double valid_fraction) {
  DatasetWriter w(path, env_args);
  for (int i = 0; i < demos; ++i) w.add(make_demo(first_length + i, i));
  w.commit(valid_fraction);
}

void run_python(const std::string& kind, const std::string& out) {
  const std::string cmd =
      std::string(FDP_PYTHON3) + " " + FDP_ROBOMIMIC_WRITER + " " + kind + " " + out;
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd << " (needs Debian's python3-h5py)";
}

TEST(data_writer, RoundTripsExactlyWithAttributesAndMasks) {
  TempDir dir;
  const auto path = dir.file("d.hdf5");
  {
    DatasetWriter w(path, "{\"env_name\": \"push\"}");
    for (int i = 0; i < 10; ++i) w.add(make_demo(3 + i, i));
    EXPECT_FALSE(fs::exists(path)) << "nothing at the target path before commit";
    w.commit(0.2, 5);
  }
  EXPECT_EQ(dir.entries(), 1u) << "temporary file renamed, not left behind";
  DatasetReader r(path);
  ASSERT_EQ(r.demos().size(), 10u);
  EXPECT_EQ(r.demos()[2], "demo_2");
  EXPECT_EQ(r.demos()[9], "demo_9");
  EXPECT_EQ(r.env_args(), "{\"env_name\": \"push\"}");
  auto train = r.mask("train"), valid = r.mask("valid");
  EXPECT_EQ(valid.size(), 2u);
  EXPECT_EQ(train.size(), 8u);
  std::set<std::string> all(train.begin(), train.end());
  all.insert(valid.begin(), valid.end());
  EXPECT_EQ(all.size(), 10u) << "train and valid are disjoint and cover every demo";
  for (int i = 0; i < 10; ++i) {
    const Demo want = make_demo(3 + i, i);
    const Demo got = r.read("demo_" + std::to_string(i));
    EXPECT_EQ(got.num_samples(), size_t(3 + i));
    EXPECT_EQ(r.info(got.name).num_samples, size_t(3 + i));
    EXPECT_EQ(got.task, "push");
    EXPECT_EQ(got.strategy, want.strategy);
    EXPECT_EQ(got.seed, 1000 + i);
    EXPECT_EQ(got.task_id, 1);
    EXPECT_EQ(got.actions.f, want.actions.f);
    EXPECT_EQ(got.states.f, want.states.f);
    EXPECT_EQ(got.rewards.f, want.rewards.f);
    EXPECT_EQ(got.dones.u8, want.dones.u8);
    ASSERT_NE(got.find_obs("hand_pos"), nullptr);
    EXPECT_EQ(got.find_obs("hand_pos")->f, want.obs[0].second.f) << "float64 bit for bit";
    ASSERT_NE(got.find_obs("agentview_image"), nullptr);
    EXPECT_EQ(got.find_obs("agentview_image")->dtype, Array::Dtype::kUint8);
    EXPECT_EQ(got.find_obs("agentview_image")->shape,
              (std::vector<size_t>{size_t(3 + i), 4, 2, 3}));
    EXPECT_EQ(got.find_obs("agentview_image")->u8, want.obs[1].second.u8);
  }
  // Selected keys only; unknown key names the demo and the keys it has.
  EXPECT_EQ(r.read("demo_1", {"hand_pos"}).obs.size(), 1u);
  expect_error([&] { r.read("demo_1", {"eef"}); }, {path, "data/demo_1", "no obs/eef", "hand_pos"});
  expect_error([&] { r.info("demo_99"); }, {path, "demo_99"});
}

TEST(data_writer, AbandonedWriterLeavesNoFile) {
  TempDir dir;
  const auto path = dir.file("d.hdf5");
  {
    DatasetWriter w(path, "{}");
    w.add(make_demo(4, 0));
  }
  EXPECT_FALSE(fs::exists(path));
  EXPECT_EQ(dir.entries(), 0u);
}

TEST(data_writer, InconsistentDemoIsRejectedWithTheGroup) {
  TempDir dir;
  DatasetWriter w(dir.file("d.hdf5"), "{}");
  w.add(make_demo(4, 0));
  Demo bad = make_demo(4, 1);
  bad.obs[0].second.shape[0] = 3;
  bad.obs[0].second.f.resize(9);
  expect_error([&] { w.add(bad); }, {"data/demo_1", "obs/hand_pos has 3 rows, actions has 4"});
  Demo empty;
  expect_error([&] { w.add(empty); }, {"no actions"});
}

TEST(data_reader, ReadsAnIndependentRobomimicFileAsItIs) {
  TempDir dir;
  const auto path = dir.file("robomimic.hdf5");
  run_python("good", path);
  DatasetReader r(path);
  EXPECT_EQ(r.demos(), (std::vector<std::string>{"demo_1", "demo_2", "demo_10"}))
      << "numeric order, whatever the creation order";
  EXPECT_EQ(r.mask("train"), (std::vector<std::string>{"demo_1", "demo_10"}));
  EXPECT_EQ(r.mask("valid"), (std::vector<std::string>{"demo_2"}));
  EXPECT_NE(r.env_args().find("Lift"), std::string::npos);
  const std::map<int, int> lengths = {{10, 7}, {2, 5}, {1, 9}};
  for (const auto& [i, n] : lengths) {
    Demo d = r.read("demo_" + std::to_string(i));
    ASSERT_EQ(d.num_samples(), size_t(n));
    EXPECT_EQ(d.task, "");
    EXPECT_EQ(d.task_id, -1);
    EXPECT_EQ(d.states.shape.size(), 0u) << "no states in this file";
    const Array* eef = d.find_obs("robot0_eef_pos");
    const Array* obj = d.find_obs("object");
    ASSERT_TRUE(eef && obj);
    EXPECT_EQ(eef->dtype, Array::Dtype::kFloat64);
    EXPECT_EQ(obj->shape, (std::vector<size_t>{size_t(n), 10}));
    EXPECT_EQ(d.actions.dtype, Array::Dtype::kFloat32);
    for (int t = 0; t < n; ++t) {
      for (int j = 0; j < 3; ++j) EXPECT_EQ(eef->f[t * 3 + j], 100.0 * i + t + j / 10.0);
      for (int j = 0; j < 10; ++j) EXPECT_EQ(obj->f[t * 10 + j], -(i + t * 0.5 + j));
      for (int j = 0; j < 7; ++j)
        EXPECT_EQ(d.actions.f[t * 7 + j], double(float(i + t / 100.0 + j / 1000.0)));
    }
    EXPECT_EQ(d.dones.f.back(), 1.0) << "int64 dones read as numbers";
  }
}

TEST(data_reader, InconsistentFilesFailWithFileGroupAndReason) {
  TempDir dir;
  const auto rows = dir.file("rows.hdf5"), attr = dir.file("attr.hdf5"),
             mask = dir.file("mask.hdf5");
  run_python("bad_rows", rows);
  run_python("bad_attr", attr);
  run_python("bad_mask", mask);
  expect_error([&] { DatasetReader r(rows); },
               {rows, "data/demo_1/obs", "robot0_eef_pos has 8 rows, actions has 9"});
  expect_error([&] { DatasetReader r(attr); },
               {attr, "data/demo_2", "num_samples = 6 but actions has 5 rows"});
  expect_error([&] { DatasetReader r(mask); }, {mask, "group mask", "mask/valid", "demo_7"});
}

// Hostile files, written by the independent h5py script: what the file declares (an attribute's
// element count, a mask's rank, a dataset's extents) is checked before anything is allocated or
// read. Before, an array attribute or a 2-D mask made H5Aread/H5Dread write past a buffer sized
// for what was assumed, the overflowing extent read nothing into a [9, 2**61, 16] array, the
// huge one asked the allocator for 1.2 TiB, and the sparse one got 151 MB of fill values.
TEST(data_reader, DeclaredSizesAreCheckedBeforeReading) {
  TempDir dir;
  std::map<std::string, std::string> file;
  for (const char* kind : {"array_attr", "array_str_attr", "mask_2d", "overflow", "huge", "sparse",
                           "text_obs", "partial", "big_chunks", "long_mask"}) {
    file[kind] = dir.file(std::string(kind) + ".hdf5");
    run_python(kind, file[kind]);
  }
  expect_error([&] { DatasetReader r(file["array_attr"]); },
               {file["array_attr"], "data/demo_2", "attribute num_samples holds 3 values"});
  expect_error(
      [&] {
        DatasetReader r(file["array_str_attr"]);
        r.attributes("demo_2");
      },
      {file["array_str_attr"], "data/demo_2", "attribute task holds 3 values"});
  expect_error([&] { DatasetReader r(file["mask_2d"]); },
               {file["mask_2d"], "mask/train has rank 2"});
  // Before, a buffer of 2 GiB was allocated (and zeroed) to read two demo names.
  expect_error([&] { DatasetReader r(file["long_mask"]); },
               {file["long_mask"], "group mask", "mask/train holds strings of 1073741824 bytes",
                "at most 1048576"});
  expect_error(
      [&] { DatasetReader r(file["overflow"]); },
      {file["overflow"], "data/demo_1/obs", "object declares shape [9, 2305843009213693952, 16]"});
  expect_error([&] { DatasetReader r(file["huge"]); },
               {file["huge"], "data/demo_1/obs", "object declares shape [9, 17179869184]",
                "more than 4294967296 bytes"});
  // Not a number type: refused at open, before HDF5 sizes a conversion buffer by the element
  // (tests/fuzz/corpus/dataset_reader/hdf5-huge-element-type: a corrupt element size made
  // H5Dread ask for 4 GiB).
  expect_error([&] { DatasetReader r(file["text_obs"]); },
               {file["text_obs"], "data/demo_1/obs",
                "object has a type of class 3 (64 bytes), not a number"});
  // Under the size bound, but stored in no chunk at all: it would read 151 MB of fill values.
  expect_error([&] { DatasetReader r(file["sparse"]); },
               {file["sparse"], "data/demo_1/obs", "object (shape [9, 2097152]) is never written"});
  // One chunk of nine never written: its row read as zeros, passed off as a demonstration's
  // (before, the file was read).
  expect_error([&] { DatasetReader r(file["partial"]); },
               {file["partial"], "data/demo_1/obs",
                "object (shape [9, 10]) is only partly written (8 of its 9 chunks)"});
  // Every chunk is read whole into a buffer of its size: 128 MiB for each row of 80 bytes.
  expect_error(
      [&] { DatasetReader r(file["big_chunks"]); },
      {file["big_chunks"], "data/demo_1/obs", "object (shape [9, 10]) is chunked in [1, 16777216]",
       "more than 67108864 bytes per chunk"});
}

TEST(data_reader, TruncatedAndForeignFilesFail) {
  TempDir dir;
  const auto path = dir.file("d.hdf5");
  {
    DatasetWriter w(path, "{}");
    for (int i = 0; i < 4; ++i) w.add(make_demo(50, i));
    w.commit();
  }
  const auto size = fs::file_size(path);
  const auto cut = dir.file("cut.hdf5");
  fs::copy_file(path, cut);
  fs::resize_file(cut, size / 2);
  expect_error(
      [&] {
        DatasetReader r(cut);
        for (const auto& d : r.demos()) r.read(d);
      },
      {cut});
  const auto tiny = dir.file("tiny.hdf5");
  fs::copy_file(path, tiny);
  fs::resize_file(tiny, 100);
  expect_error([&] { DatasetReader r(tiny); }, {tiny, "truncated"});
  const auto text = dir.file("text.hdf5");
  std::ofstream(text) << "not hdf5 at all";
  expect_error([&] { DatasetReader r(text); }, {text, "not an HDF5 file"});
  expect_error([&] { DatasetReader r(dir.file("missing.hdf5")); },
               {"missing.hdf5", "no such file"});
}

std::string bytes_of(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

// A file image in memory reads exactly as the file does; a bad image is refused by name.
TEST(data_reader, FileImageInMemoryReadsAsTheFile) {
  TempDir dir;
  const auto path = dir.file("d.hdf5");
  write_demos(path, "{\"env\": 1}", 3, 20, 0.34);
  const auto bytes = bytes_of(path);
  DatasetReader from_file(path), from_memory("received.hdf5", bytes.data(), bytes.size());
  ASSERT_EQ(from_memory.demos(), from_file.demos());
  EXPECT_EQ(from_memory.env_args(), from_file.env_args());
  EXPECT_EQ(from_memory.mask("valid"), from_file.mask("valid"));
  for (const auto& d : from_file.demos()) {
    const auto a = from_file.read(d), b = from_memory.read(d);
    EXPECT_EQ(a.actions.f, b.actions.f) << d;
    EXPECT_EQ(a.find_obs("agentview_image")->u8, b.find_obs("agentview_image")->u8) << d;
    EXPECT_EQ(a.seed, b.seed) << d;
  }
  expect_error([&] { DatasetReader r("garbage.hdf5", "not hdf5", 8); },
               {"garbage.hdf5", "not an HDF5 file image"});
  const auto half = bytes.substr(0, bytes.size() / 2);
  expect_error(
      [&] {
        DatasetReader r("half.hdf5", half.data(), half.size());
        for (const auto& d : r.demos()) r.read(d);
      },
      {"half.hdf5"});
}

// Regression: a reader whose constructor threw after opening the file (a bad mask, a missing
// group) never closed it, so a process that kept refusing bad files kept them all open.
TEST(data_reader, ARefusedFileIsClosed) {
  TempDir dir;
  const auto mask = dir.file("mask.hdf5");
  run_python("bad_mask", mask);
  const auto open_files = [] { return H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_FILE); };
  const auto before = open_files();
  for (int i = 0; i < 5; ++i) expect_error([&] { DatasetReader r(mask); }, {mask, "mask/valid"});
  EXPECT_EQ(open_files(), before);
}

// A file that makes libhdf5 itself overflow its heap (H5Aexists decoding a corrupt object
// header; found by fuzzing; nothing checkable before the call prevents it) is read first by a
// throw-away child. Under ASan the child dies on the overflow and the file is refused by name,
// this process never having called libhdf5 on it (before, the test process died); without ASan
// the overflow is a silent read and the file is refused or read. Either way this process goes
// on reading good files, and no checking child is left behind.
TEST(data_reader, AFileThatCrashesTheHdf5LibraryIsRefusedAndTheReaderGoesOn) {
  const std::string crasher = FDP_HDF5_CRASHER;
  const auto bytes = bytes_of(crasher);
  ASSERT_GT(bytes.size(), 1000u) << crasher;
  bool refused = false;
  std::string error;
  try {
    DatasetReader r("crasher.hdf5", bytes.data(), bytes.size());
    r.read_everything(true);
  } catch (const InputError& e) {
    refused = true;
    error = e.what();
    EXPECT_NE(error.find("crasher.hdf5"), std::string::npos) << error;
  }
#if defined(__SANITIZE_ADDRESS__)
  EXPECT_TRUE(refused);
  EXPECT_NE(error.find("crashed the HDF5 library"), std::string::npos) << error;
#else
  (void)refused;
#endif
  TempDir dir;
  const auto path = dir.file("good.hdf5");
  write_demos(path, "{}", 3, 5, 0.34);
  DatasetReader good(path);
  EXPECT_EQ(good.read("demo_2").num_samples(), 7u);
  EXPECT_EQ(::waitpid(-1, nullptr, WNOHANG), -1) << "a checking child was left";
}

// A 20,800-byte file (found by fuzzing) on which libhdf5 allocated 3 GiB and wrote more than
// 2 GiB of it: an image array chunked in [1, 268435460, 4, 3], a chunk libhdf5 allocates and
// fills to read any row. Refused by name, by the chunk bound, in the checking child (whose
// memory limit, 1 GiB, killed it before the bound existed), this process never having read it
// (before either, the fuzzer stopped on its memory limit, and a learner handed the file would
// have used the 3 GiB itself).
TEST(data_reader, AFileThatMakesTheHdf5LibraryUseGigabytesIsRefusedWithoutUsingThemHere) {
  const auto bytes = bytes_of(FDP_HDF5_MEMORY_HOG);
  ASSERT_EQ(bytes.size(), 20800u);
  const int64_t rss_before = process::current_rss_bytes();
  try {
    DatasetReader r("hog.hdf5", bytes.data(), bytes.size());
    r.read_everything(true);
    ADD_FAILURE() << "the file was read";
  } catch (const InputError& e) {
    const std::string error = e.what();
    EXPECT_NE(error.find("hog.hdf5"), std::string::npos) << error;
    EXPECT_NE(error.find("chunked in [1, 268435460, 4, 3]"), std::string::npos) << error;
  }
  EXPECT_LT(process::current_rss_bytes() - rss_before, int64_t(100) << 20);
  EXPECT_EQ(::waitpid(-1, nullptr, WNOHANG), -1) << "a checking child was left";
}

// Indexing asks libhdf5 only each demo's type. It asked for all of the object info, which also
// sizes every group's B-tree and local heap by loading them: this 20 KB file (found by the
// fuzzer) made that take 1 GiB, so the checking child was killed at its limit after seconds.
TEST(data_reader, IndexingLoadsNoGroupsHeapToLearnItsType) {
  const auto bytes = bytes_of(FDP_HDF5_HEAP_CLAIMS);
  ASSERT_EQ(bytes.size(), 20800u);
  // In a child with 256 MiB to grow by: before, it was killed there (kOverMemory).
  const auto o = isolated::run(
      [&] {
        DatasetReader r("heaps.hdf5", bytes.data(), bytes.size(),
                        DatasetReader::Isolation::kInProcess);
        r.read_everything(true);
      },
      std::chrono::seconds(60), int64_t(256) << 20);
  EXPECT_TRUE(o.kind == isolated::Outcome::Kind::kOk || o.kind == isolated::Outcome::Kind::kError)
      << o.message;
  if (o.kind == isolated::Outcome::Kind::kError) {
    EXPECT_NE(o.message.find("heaps.hdf5"), std::string::npos) << o.message;
  }
}

// The checking child's limits are the caller's: on this 20 KB file (found by fuzzing) libhdf5
// allocates without end while it loads a group's local heap, so the child is stopped by
// whichever limit comes first, and the error names it.
TEST(data_reader, TheCheckingChildStopsAtTheLimitsItWasGiven) {
  const auto bytes = bytes_of(FDP_HDF5_ENDLESS_HEAP);
  ASSERT_EQ(bytes.size(), 20800u);
  const auto refusal = [&](CheckLimits limits) {
    try {
      DatasetReader r("endless.hdf5", bytes.data(), bytes.size(),
                      DatasetReader::Isolation::kCheckInChild, limits);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("(read)");
  };
  auto error = refusal({std::chrono::seconds(60), int64_t(64) << 20});
  EXPECT_NE(error.find("endless.hdf5"), std::string::npos) << error;
  EXPECT_NE(error.find("more than the 64 MiB allowed"), std::string::npos) << error;
  // No memory limit it could reach in a second: the time limit stops it.
  error = refusal({std::chrono::seconds(1), int64_t(64) << 30});
  EXPECT_NE(error.find("did not finish within 1 s"), std::string::npos) << error;
  EXPECT_EQ(::waitpid(-1, nullptr, WNOHANG), -1) << "a checking child was left";
}

// The check a child runs reads what a reader can read: entire, or (above
// kWholeCheckBytes) everything but the middle rows of image arrays; a file cut short fails it by
// name either way, and a file the child refuses gets the child's own error, as an in-process
// open would give it.
TEST(data_reader, TheCheckReadsEveryPartAndPassesOnTheChildsError) {
  TempDir dir;
  const auto path = dir.file("d.hdf5");
  write_demos(path, "{\"env\": 1}", 4, 30, 0.25);
  DatasetReader r(path, DatasetReader::Isolation::kInProcess);
  r.read_everything(true);
  r.read_everything(false);
  const auto bytes = bytes_of(path);
  const auto cut = bytes.substr(0, bytes.size() * 3 / 4);
  for (bool whole : {true, false}) {
    expect_error(
        [&] {
          DatasetReader c("cut.hdf5", cut.data(), cut.size(), DatasetReader::Isolation::kInProcess);
          c.read_everything(whole);
        },
        {"cut.hdf5"});
  }
  // The same refusal through the child: its message, not a crash report.
  bool refused = false;
  try {
    DatasetReader c("cut.hdf5", cut.data(), cut.size());
    c.read_everything(true);
  } catch (const InputError& e) {
    refused = true;
    EXPECT_NE(std::string(e.what()).find("cut.hdf5"), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find("process that checks"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(refused);
  const auto text = dir.file("text.hdf5");
  std::ofstream(text) << "not hdf5 at all";
  expect_error([&] { DatasetReader c(text); }, {text, "not an HDF5 file"});
}

// An image array above kCheckSlabBytes is checked in slabs of rows, and every row is read: a
// corrupt chunk in its middle fails the whole check (in the child, by its own error), while
// the quick check of the first and last rows passes it.
TEST(data_reader, TheCheckReadsEveryRowOfAnImageArrayLargerThanASlab) {
  TempDir dir;
  const auto path = dir.file("long.hdf5");
  constexpr size_t kRows = 5600, kRow = 64 * 64 * 3;  // 68.8 MB: two slabs and a part
  static_assert(kRows * kRow > DatasetReader::kCheckSlabBytes);
  {
    Demo d = make_demo(kRows, 0);
    d.obs[1] = {"agentview_image",
                Array::bytes({kRows, 64, 64, 3}, std::vector<uint8_t>(kRows * kRow, 9))};
    DatasetWriter w(path, "{}");
    w.add(d);
    w.commit(0.0);
  }
  DatasetReader(path, DatasetReader::Isolation::kInProcess).read_everything(true);
  // Where the middle row's chunk is stored (fdp's writer: one row per chunk), then garbage there.
  haddr_t address = 0;
  hsize_t stored = 0;
  {
    hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    hid_t ds = H5Dopen2(f, "data/demo_0/obs/agentview_image", H5P_DEFAULT);
    hsize_t offset[4] = {0, 0, 0, 0};
    unsigned filter_mask = 0;
    hid_t space = H5Dget_space(ds);
    ASSERT_GE(H5Dget_chunk_info(ds, space, kRows / 2, offset, &filter_mask, &address, &stored), 0);
    EXPECT_EQ(offset[0], kRows / 2);
    H5Sclose(space);
    H5Dclose(ds);
    H5Fclose(f);
  }
  ASSERT_GT(stored, 0u);
  {
    std::fstream io(path, std::ios::in | std::ios::out | std::ios::binary);
    io.seekp(static_cast<std::streamoff>(address));
    const std::string garbage(stored, '\xff');
    io.write(garbage.data(), static_cast<std::streamsize>(garbage.size()));
  }
  DatasetReader(path, DatasetReader::Isolation::kInProcess).read_everything(false);
  expect_error(
      [&] { DatasetReader(path, DatasetReader::Isolation::kInProcess).read_everything(true); },
      {path, "agentview_image"});
  // The default reader's child runs the whole check (the file is below kWholeCheckBytes).
  expect_error([&] { DatasetReader r(path); }, {path, "agentview_image"});
}

}  // namespace
}  // namespace fdp::data
