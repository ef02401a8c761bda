#pragma once
// The evaluation report: one schema for every evaluator (`fdp_sim eval`, `fdp_learner eval`,
// router-backed and distributed `fdp_ctl eval`), written and read here only, so plots, the
// experiment scripts and tests read what the evaluators write whatever wrote it.
//
//   report::EvalReport r;  ... fill r.tasks with report::TaskResult::from(episodes)
//   report::write(path, r);             // atomically; "schema_version": 1
//   auto back = report::read(path);     // named errors; also reads version-less (older) reports
//
// JSON (keys in this order; a non-finite number is null):
//   {"schema": "fdp.eval_report", "schema_version": 1, "evaluator", "policy", "policy_detail",
//    "seed", "episodes_per_task", "execute", "successes", "episodes", "success_rate",
//    "held_out": true|false|null, "training_sources": [...], "overlapping_seeds": {task: [...]},
//    "metrics": {name: number}, "distributed": null | {"eval_id", "seconds", "workers",
//    "reassigned", "duplicates", "refused"},
//    "tasks": [{"task", "task_id", "episodes", "successes", "success_rate", "ci95_low",
//               "ci95_high", "mean_steps", "not_run", "per_tag": {tag: {"episodes", "successes"}},
//               "episodes_detail": [{"index", "seed", "tag", "success", "steps",
//                                    "total_reward", "worker", "attempts", "rerun", "error",
//                                    "video"}]}]}
// "episodes" of a task counts the episodes that ran (an episode no worker could run is in
// "not_run" and in the detail with its error); "steps" is the first success step of a
// successful episode, else the steps executed.
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "common/json.h"
#include "data/provenance.h"

namespace fdp::report {

inline constexpr int kSchemaVersion = 1;
inline constexpr const char* kSchema = "fdp.eval_report";

struct Episode {
  uint64_t index = 0;  // within the task
  uint64_t seed = 0;
  std::string tag;  // the scripted strategy, or ""
  bool success = false;
  int64_t steps = 0;
  double total_reward = 0;
  std::string worker;  // distributed: who ran the counted attempt
  uint32_t attempts = 1;
  bool rerun = false;
  std::string error;  // non-empty: it never ran
  std::string video;  // a film of it (path), or ""
  bool ran() const { return error.empty(); }
};

struct TaskResult {
  std::string task;
  int task_id = 0;
  int64_t episodes = 0, successes = 0, not_run = 0;  // episodes: those that ran
  double mean_steps = 0;
  std::map<std::string, std::pair<int64_t, int64_t>> per_tag;  // tag: episodes, successes
  std::vector<Episode> detail;
  // The counts and means of these episodes.
  static TaskResult from(std::string task, int task_id, std::vector<Episode> episodes);
  double success_rate() const { return episodes ? double(successes) / double(episodes) : 0.0; }
  std::pair<double, double> ci95() const;  // Wilson
};

struct Distributed {
  std::string eval_id;
  double seconds = 0;
  std::vector<std::string> workers;
  uint64_t reassigned = 0, duplicates = 0, refused = 0;  // refused: results not for their episode
};
bool operator==(const Episode& a, const Episode& b);
bool operator==(const TaskResult& a, const TaskResult& b);
bool operator==(const Distributed& a, const Distributed& b);

struct EvalReport {
  std::string evaluator;  // "fdp_sim eval", "fdp_learner eval", "fdp_ctl eval"
  std::string policy, policy_detail;
  uint64_t seed = 0;  // of each task's first episode
  int episodes_per_task = 0;
  int execute = 0;
  data::SeedCheck seed_check;
  std::vector<std::pair<std::string, double>> metrics;
  std::optional<Distributed> distributed;
  std::vector<TaskResult> tasks;
  int64_t successes() const;
  int64_t episodes() const;  // that ran
};

json::Json to_json(const EvalReport& report);
// `where` names the source in errors ("evaluation report r.json").
EvalReport from_json(const json::Json& j, const std::string& where);
void write(const std::string& path, const EvalReport& report);
EvalReport read(const std::string& path);

}  // namespace fdp::report
