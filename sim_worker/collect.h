#pragma once
// Many episodes of one task in one process: OpenMP threads, each with its own Env (own mjData),
// policy and (optionally) renderer. Results come back in seed order whatever the thread count,
// so a collection is reproducible.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "data/dataset.h"
#include "sim_worker/runner.h"

namespace fdp::sim {

using PolicyFactory = std::function<std::unique_ptr<Policy>()>;

struct BatchOptions {
  int threads = 0;               // 0: the OpenMP default (OMP_NUM_THREADS)
  int width = 0, height = 0;     // > 0: render RGB observations
  std::string camera;            // "" = the task's camera
  int steps_after_success = -1;  // see EpisodeOptions
  double control_period_s = 0;   // see EpisodeOptions
  bool record = false;
  std::function<void()> on_episode_done;  // called (serialised) after each episode
  // Called (serialised) after each episode with its result and the policy that ran it.
  std::function<void(const Policy&, const EpisodeResult&)> on_result;
};

std::vector<EpisodeResult> run_episodes(const std::shared_ptr<const Task>& task,
                                        const PolicyFactory& make_policy,
                                        const std::vector<uint64_t>& seeds,
                                        const BatchOptions& options,
                                        std::vector<EpisodeRecord>* records = nullptr);

// One recorded episode as a dataset demo (obs keys from layout.h, plus agentview_image).
data::Demo to_demo(const Task& task, const EpisodeResult& result, const EpisodeRecord& record);

struct CollectOptions {
  int episodes = 10;  // successful demos wanted
  uint64_t seed = 0;  // episode k of the collection uses seed + k
  std::string strategy = "mixed";
  int width = 0, height = 0;  // images (agentview_image) when > 0
  std::string camera;         // "" = the task's camera (TaskSpec.camera)
  int threads = 0;
  int steps_after_success = 10;  // a demo ends this many steps after its first success
  bool keep_failures = false;    // false: failed episodes are dropped and more seeds are tried
  double valid_fraction = 0.1;
  std::function<void(int done, int wanted)> progress;
};

struct CollectSummary {
  int demos = 0, attempts = 0, failures = 0;
  long samples = 0;
  double seconds = 0;
  std::vector<std::pair<std::string, int>> per_strategy;  // demos per strategy
};

// Collects demonstrations of `task` with scripted demonstrators into the HDF5 file `out`.
CollectSummary collect(const std::shared_ptr<const Task>& task, const std::string& out,
                       const CollectOptions& options);

}  // namespace fdp::sim
