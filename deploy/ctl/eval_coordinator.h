#pragma once
// fdp_ctl eval: spreads the episodes of an evaluation over every live simulation worker
// (`fdp_sim worker`), one episode per worker at a time, and collects their EpisodeResults.
//   - Episode k of task t has seed `seed + k` (what `fdp_sim eval` and `fdp_learner eval` use),
//     so the table matches a one-host run for the same seeds whoever ran each episode.
//   - A worker unheard for `worker_timeout` (its heartbeat is 1 s) is lost: its episode goes to
//     another worker (attempt + 1) and is marked re-run. A worker that is heard again (a link
//     restored) rejoins and gets new episodes.
//   - An episode running longer than `episode_timeout` is re-run elsewhere as well.
//   - The first result of an episode counts; later ones (the lost worker answering after all)
//     are counted as duplicates and ignored, so every episode is counted exactly once.
//   - An episode a worker could not run (error in the result) is retried up to `max_attempts`.
//   - A result whose task or seed is not its episode's, or whose attempt was never sent, is
//     refused (logged, not counted). At most 256 results wait between two passes of the loop; a
//     flood beyond that is dropped and counted as refused too (a true result dropped this way
//     comes again: its idle worker is sent the episode again).
//   - Films: the first `videos` episodes of each task are filmed by the worker that runs them
//     (EpisodeRequest::video_width/height); the counted attempt's mp4 is written atomically to
//     `video_dir`/<task>_seed<seed>.mp4 and named in the report.
#include <chrono>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "data/provenance.h"
#include "deploy/ctl/graph_monitor.h"
#include "report/eval_report.h"

namespace fdp::ctl {

struct EvalPlan {
  std::vector<std::string> tasks;
  int episodes = 10;                     // per task
  uint64_t seed = data::kFirstEvalSeed;  // of each task's first episode (held out by default)
  uint32_t top_k = 0;
  data::TrainingSeeds trained_on;  // the outcome says whether any evaluated seed is among them
  std::string video_dir;           // "": no films
  int videos = 1;                  // with video_dir: episodes filmed per task (its first ones)
  uint32_t video_width = 320, video_height = 240;
};

struct EvalSettings {
  std::chrono::milliseconds worker_timeout{4000};
  std::chrono::milliseconds episode_timeout{300000};
  std::chrono::milliseconds wait_for_workers{30000};  // with none alive, give up after this
  int max_attempts = 3;
  // Called after each counted episode (done, total).
  std::function<void(size_t, size_t)> progress;
};

struct EpisodeOutcome {
  uint64_t index = 0;
  std::string task;
  uint32_t task_id = 0;
  uint64_t seed = 0;
  bool done = false, success = false;
  uint32_t steps = 0;
  double total_reward = 0;
  std::string worker;  // who ran the counted attempt
  uint32_t attempts = 0;
  bool rerun = false;   // assigned more than once
  std::string error;    // the last error, when it never ran
  bool filmed = false;  // a film was asked for
  std::string video;    // where its film was written; "" if none came (filmed: see the log)
};

struct EvalOutcome {
  std::string eval_id;
  std::vector<EpisodeOutcome> episodes;
  std::vector<std::string> workers;  // every worker that got an episode
  uint64_t duplicates = 0, reassigned = 0, refused = 0;
  double seconds = 0;
  data::SeedCheck seed_check;
  bool complete() const;
};

EvalOutcome run_evaluation(GraphMonitor& monitor, const EvalPlan& plan,
                           const EvalSettings& settings);

// Per task: episodes, successes, rate with its 95% Wilson interval, mean steps; then the total
// and which episodes were re-run, and whether the initial states were held out.
void print_table(std::FILE* out, const EvalOutcome& outcome, const EvalPlan& plan);
// The outcome in the schema every evaluator writes (report/eval_report.h): an episode no
// worker could run is "not run", with its error.
report::EvalReport to_report(const EvalOutcome& outcome, const EvalPlan& plan);
void write_json(const std::string& path, const EvalOutcome& outcome, const EvalPlan& plan);

}  // namespace fdp::ctl
