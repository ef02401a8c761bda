// A demonstration dataset as the learner reads it, from an HDF5 file image in memory
// (DatasetReader's in-memory constructor): indexed, then every demo's attributes and arrays,
// the masks and the env_args read, and a few image rows as the sequence sampler reads them.
// Anything but a named fdp::Error is a finding.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "common/error.h"
#include "data/dataset.h"
#include "tests/fuzz/fuzz_target.h"

namespace {
// Tighter than the defaults, which are the same checks at other numbers: many mutants make
// libhdf5 allocate without end while it loads a group's local heap, until the checking child
// is killed, and under ASan each MiB allowed costs 2-3 ms (2-3 s an input at 1 GiB, 0.65 s at
// 256 MiB, against ~10 ms for the rest). 64 MiB admits all the reader may read of an input this
// size: a 20 KB file may declare ~22 MB of arrays (1100 times what it stores). 60 s ends a hung
// child well before libFuzzer's own 120 s.
constexpr fdp::data::CheckLimits kLimits{std::chrono::seconds(60), int64_t(64) << 20};
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    fdp::data::DatasetReader r("fuzz.hdf5", data, size,
                               fdp::data::DatasetReader::Isolation::kCheckInChild, kLimits);
    r.env_args();
    for (const char* m : {"train", "valid"})
      if (r.has_mask(m)) r.mask(m);
    for (const auto& d : r.demos()) {
      r.attributes(d);
      const auto demo = r.read(d);
      for (const auto& [key, shape] : r.info(d).obs_shapes) {
        const auto* a = demo.find_obs(key);
        fdp::fuzz::require(a && a->shape == shape, "dataset_reader",
                           "an array read differs in shape from what the index declared");
        if (a->dtype == fdp::data::Array::Dtype::kUint8 && a->rows() > 0) {
          r.read_rows_u8(d, key, a->rows() - 1, 1);
        }
      }
    }
  } catch (const fdp::Error&) {
    // Malformed, truncated or hostile: refused with a named error.
  }
  return 0;
}

namespace fdp::fuzz {
namespace {
// A small dataset as fdp_sim collect writes it (low-dim keys, an image key, masks), as bytes.
std::string written(int demos, bool images) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("fdp_fuzz_seed_" + std::to_string(::getpid()) + ".hdf5");
  {
    data::DatasetWriter w(path.string(), R"({"env_name": "reach"})");
    for (int i = 0; i < demos; ++i) {
      data::Demo d;
      d.task = "reach";
      d.strategy = "direct";
      d.seed = i;
      d.task_id = 0;
      const size_t t = 3 + i;
      d.obs.emplace_back("robot0_eef_pos",
                         data::Array::float64({t, 3}, std::vector<double>(3 * t, 0.5)));
      if (images)
        d.obs.emplace_back("agentview_image",
                           data::Array::bytes({t, 4, 4, 3}, std::vector<uint8_t>(48 * t, 7)));
      d.actions = data::Array::float64({t, 4}, std::vector<double>(4 * t, -0.25));
      std::vector<uint8_t> dones(t, 0);
      dones.back() = 1;
      d.dones = data::Array::bytes({t}, dones);
      d.rewards = data::Array::float64({t}, std::vector<double>(t, 0.0));
      w.add(d);
    }
    w.commit(0.5);
  }
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::filesystem::remove(path);
  return bytes;
}
}  // namespace

std::vector<std::string> seeds() { return {written(2, false), written(2, true)}; }
}  // namespace fdp::fuzz
