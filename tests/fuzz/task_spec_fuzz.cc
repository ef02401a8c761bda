// A task spec (text format, proto/fdp/task_spec.proto) as a worker or fdp_sim reads it: parsed
// and every name resolved against the suite's compiled MJCFs (Task::parse; each MJCF compiled
// once, a copy handed to each input, so the fuzzer spends its time in the spec, not in
// MuJoCo's compiler). An MJCF path outside the suite is refused, never opened. Anything but a
// named fdp::Error is a finding.
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>

#include "common/error.h"
#include "sim_worker/task.h"
#include "tests/fuzz/fuzz_target.h"

#ifndef FDP_SOURCE_DIR
#error "FDP_SOURCE_DIR must name the source tree (the shipped task specs are the seeds)"
#endif

namespace {
namespace fs = std::filesystem;
const fs::path kTasks = fs::path(FDP_SOURCE_DIR) / "sim_worker" / "tasks";

using Model = std::unique_ptr<mjModel, decltype(&mj_deleteModel)>;

// Every MJCF of the suite, compiled once, by normalised path (deleted at exit: LeakSanitizer
// reported the models as leaked once the map of raw pointers was destroyed).
const std::map<std::string, Model>& suite_models() {
  static const auto models = [] {
    std::map<std::string, Model> m;
    for (const auto& e : fs::directory_iterator(kTasks)) {
      if (e.path().extension() != ".xml") continue;
      char err[1024] = {0};
      mjModel* model = mj_loadXML(e.path().c_str(), nullptr, err, sizeof err);
      fdp::fuzz::require(model != nullptr, "task_spec", "a suite MJCF does not compile");
      m.emplace(e.path().lexically_normal().string(), Model(model, mj_deleteModel));
    }
    return m;
  }();
  return models;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto& models = suite_models();
  try {
    auto task = fdp::sim::Task::parse(
        std::string(reinterpret_cast<const char*>(data), size), (kTasks / "fuzz.pbtxt").string(),
        [&](const std::string& mjcf) -> mjModel* {
          auto it = models.find(fs::path(mjcf).lexically_normal().string());
          if (it == models.end()) fdp::fail("fuzz: MJCF {} is not one of the suite's", mjcf);
          return mj_copyModel(nullptr, it->second.get());
        });
    // What a worker asks of a loaded task.
    task->strategy_names();
    task->env_args_json();
  } catch (const fdp::Error&) {
    // Malformed or naming what the model lacks: refused with a named error.
  }
  return 0;
}

namespace fdp::fuzz {
std::vector<std::string> seeds() {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(kTasks)) {
    if (e.path().extension() != ".pbtxt") continue;
    std::ifstream in(e.path());
    std::stringstream s;
    s << in.rdbuf();
    out.push_back(s.str());
  }
  return out;
}
}  // namespace fdp::fuzz
