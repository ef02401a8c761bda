#pragma once
// Closed-loop evaluation over tasks with any Policy, and its report: the text table and JSON
// that `fdp_sim eval` prints. `fdp_learner eval` (in-process checkpoint) and the router-backed
// evaluation call the same functions, so every evaluator reports alike.
//
//   auto report = fdp::sim::evaluate(tasks, make_policy, {.episodes = 50});
//   fdp::sim::print_report(stdout, report);
//   fdp::sim::write_report_json("eval.json", report);
#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "data/provenance.h"
#include "report/eval_report.h"
#include "sim_worker/collect.h"

namespace fdp::sim {

struct EvalOptions {
  int episodes = 10;                     // per task; episode k uses seed + k
  uint64_t seed = data::kFirstEvalSeed;  // held out from collections by default
  // What the policy was trained on: the report says whether any evaluated seed is among them.
  data::TrainingSeeds trained_on;
  // Actions executed from each chunk before the policy is asked again (0: all it returns, e.g.
  // a diffusion policy's n_action_steps); sim_worker/chunking.h.
  int execute = 0;
  int threads = 0;             // OpenMP threads (0: OMP_NUM_THREADS)
  bool show_progress = false;  // common/progress.h, on stderr
  // > 0: render every observation at width x height from `camera` ("": the task's camera), for
  // policies that see images.
  int width = 0, height = 0;
  std::string camera;
  double control_hz = 0;  // > 0: each step paced to 1 / control_hz s, as a robot runs (runner.h)
  std::string evaluator = "fdp_sim eval";  // the program, recorded in the report
  std::string policy_name = "scripted";    // recorded in the report
  std::string policy_detail;               // e.g. the scripted strategy, a checkpoint path
  // Called (serialised) after each episode with the policy that ran it (e.g. to publish it).
  std::function<void(const Policy&, const EpisodeResult&)> on_episode;
};

struct TaskReport {
  std::string task;
  int task_id = 0;
  std::vector<EpisodeResult> episodes;
  int successes() const;
  double success_rate() const;
};

struct EvalReport {
  EvalOptions options;
  std::vector<TaskReport> tasks;
  data::SeedCheck seed_check;
  // Figures the evaluator adds (e.g. act() latency), written under "metrics" in the JSON.
  std::vector<std::pair<std::string, double>> metrics;
  int successes() const;
  int episodes() const;
};

EvalReport evaluate(const std::vector<std::shared_ptr<const Task>>& tasks,
                    const PolicyFactory& make_policy, const EvalOptions& options);

// One line per task (success with its 95% Wilson interval, mean steps, per-tag counts), the
// total if several tasks, then whether the initial states were held out.
void print_report(std::FILE* out, const EvalReport& report);
// A film of one evaluated episode, for a person to watch: an mp4 and/or a contact sheet (PNG)
// at width x height from `camera` ("": the task's), whatever the policy itself sees.
struct VideoRequest {
  std::string video, sheet;  // paths; empty: not written
  int width = 320, height = 240;
  std::string camera;
  bool wanted() const { return !video.empty() || !sheet.empty(); }
};
// Runs the first episode `options` evaluates on `task` (seed options.seed, its execute count,
// its rendering for image policies) again with a fresh policy and films it. Returns its result.
EpisodeResult record_episode(const std::shared_ptr<const Task>& task,
                             const PolicyFactory& make_policy, const EvalOptions& options,
                             const VideoRequest& request);

// The report in the schema every evaluator writes (report/eval_report.h).
report::EvalReport to_report(const EvalReport& report);
void write_report_json(const std::string& path, const EvalReport& report);

}  // namespace fdp::sim
