#include "sim_worker/evaluate.h"

#include <algorithm>
#include <map>

#include "common/confidence.h"
#include "common/error.h"
#include "common/progress.h"
#include "sim_worker/chunking.h"
#include "sim_worker/task.h"
#include "sim_worker/video.h"

namespace fdp::sim {

int TaskReport::successes() const {
  int n = 0;
  for (const auto& e : episodes) n += e.success;
  return n;
}

double TaskReport::success_rate() const {
  return episodes.empty() ? 0.0 : static_cast<double>(successes()) / episodes.size();
}

int EvalReport::successes() const {
  int n = 0;
  for (const auto& t : tasks) n += t.successes();
  return n;
}

int EvalReport::episodes() const {
  int n = 0;
  for (const auto& t : tasks) n += static_cast<int>(t.episodes.size());
  return n;
}

EvalReport evaluate(const std::vector<std::shared_ptr<const Task>>& tasks,
                    const PolicyFactory& make_policy, const EvalOptions& options) {
  if (options.episodes <= 0) fail("evaluate: episodes must be positive, got {}", options.episodes);
  if (options.execute < 0) fail("evaluate: --execute must be >= 0, got {}", options.execute);
  EvalReport report;
  report.options = options;
  std::map<std::string, std::vector<uint64_t>> evaluated;
  for (const auto& task : tasks) {
    auto& seeds = evaluated[task->name()];
    for (int i = 0; i < options.episodes; ++i) seeds.push_back(options.seed + i);
  }
  report.seed_check = data::check_seeds(options.trained_on, evaluated);
  data::warn_unless_held_out(report.seed_check);
  std::unique_ptr<Progress> bar;
  if (options.show_progress)
    bar = std::make_unique<Progress>("eval", int64_t(tasks.size()) * options.episodes);
  int64_t done = 0, successes = 0;
  for (const auto& task : tasks) {
    const auto& seeds = evaluated.at(task->name());
    BatchOptions bo;
    bo.threads = options.threads;
    bo.on_result = [&](const Policy& p, const EpisodeResult& r) {  // serialised
      if (options.on_episode) options.on_episode(p, r);
      successes += r.success;
      if (bar) bar->update(++done, fmt::format("episodes, {} successes", successes));
    };
    bo.width = options.width;
    bo.height = options.height;
    bo.camera = options.camera;
    bo.control_period_s = options.control_hz > 0 ? 1.0 / options.control_hz : 0;
    TaskReport tr;
    tr.task = task->name();
    tr.task_id = task->task_id();
    tr.episodes = run_episodes(task, executing_first(make_policy, options.execute), seeds, bo);
    report.tasks.push_back(std::move(tr));
  }
  // What the control loop waited for chunks: an episode's first chunk (nothing to execute
  // meanwhile) apart from the later ones, where acting ahead hides the policy's latency.
  int64_t later = 0;
  double first_wait = 0, later_wait = 0;
  for (const auto& t : report.tasks) {
    for (const auto& e : t.episodes) {
      first_wait += e.first_act_wait_seconds;
      later_wait += e.act_wait_seconds;
      later += std::max(0, e.chunks - 1);
    }
  }
  const int n = report.episodes();
  if (n > 0) report.metrics.emplace_back("chunk_wait_ms_first", 1e3 * first_wait / n);
  if (later > 0) {
    report.metrics.emplace_back("chunk_wait_ms_later", 1e3 * later_wait / later);
    report.metrics.emplace_back("chunks_later", static_cast<double>(later));
  }
  return report;
}

EpisodeResult record_episode(const std::shared_ptr<const Task>& task,
                             const PolicyFactory& make_policy, const EvalOptions& options,
                             const VideoRequest& request) {
  if (request.width <= 0 || request.height <= 0)
    fail("video size {}x{}: must be positive", request.width, request.height);
  Env env(task);
  Renderer film(task->model(), request.width, request.height);
  std::unique_ptr<Renderer> eyes;  // what an image policy sees, at its own size
  if (options.width > 0)
    eyes = std::make_unique<Renderer>(task->model(), options.width, options.height);
  auto policy = executing_first(make_policy, options.execute)();
  EpisodeOptions eo;
  eo.seed = options.seed;
  eo.renderer = eyes.get();
  eo.camera_id = eyes ? task->camera(options.camera) : -1;
  eo.video = &film;
  eo.video_camera_id = task->camera(request.camera);
  std::vector<uint8_t> frames;
  eo.video_frames = &frames;
  const auto result = run_episode(env, *policy, eo);
  if (!request.video.empty())
    write_video(request.video, frames, request.width, request.height, film_fps());
  if (!request.sheet.empty())
    write_contact_sheet(request.sheet, frames, request.width, request.height);
  return result;
}

report::EvalReport to_report(const EvalReport& r) {
  report::EvalReport out;
  out.evaluator = r.options.evaluator;
  out.policy = r.options.policy_name;
  out.policy_detail = r.options.policy_detail;
  out.seed = r.options.seed;
  out.episodes_per_task = r.options.episodes;
  out.execute = r.options.execute;
  out.seed_check = r.seed_check;
  out.metrics = r.metrics;
  for (const auto& t : r.tasks) {
    std::vector<report::Episode> eps;
    for (size_t k = 0; k < t.episodes.size(); ++k) {
      const auto& e = t.episodes[k];
      report::Episode re;
      re.index = k;
      re.seed = e.seed;
      re.tag = e.tag;
      re.success = e.success;
      re.steps = e.success ? e.first_success_step : e.length;
      re.total_reward = e.total_reward;
      eps.push_back(std::move(re));
    }
    out.tasks.push_back(report::TaskResult::from(t.task, t.task_id, std::move(eps)));
  }
  return out;
}

void print_report(std::FILE* out, const EvalReport& eval) {
  const auto report = to_report(eval);
  for (const auto& t : report.tasks) {
    const auto [lo, hi] = t.ci95();
    std::fprintf(
        out, "%-22s success %3lld/%-3lld (%5.1f%%, 95%% CI %3.0f-%3.0f%%)  mean steps %6.1f",
        t.task.c_str(), static_cast<long long>(t.successes), static_cast<long long>(t.episodes),
        100.0 * t.success_rate(), 100 * lo, 100 * hi, t.mean_steps);
    for (const auto& [tag, ns] : t.per_tag)
      if (!tag.empty())
        std::fprintf(out, "  %s %lld/%lld", tag.c_str(), static_cast<long long>(ns.second),
                     static_cast<long long>(ns.first));
    std::fprintf(out, "\n");
  }
  if (report.tasks.size() > 1)
    std::fprintf(
        out, "%-22s success %3lld/%-3lld (%5.1f%%)\n", "all",
        static_cast<long long>(report.successes()), static_cast<long long>(report.episodes()),
        100.0 * double(report.successes()) / double(std::max<int64_t>(report.episodes(), 1)));
  std::fprintf(out, "seeds %llu..%llu per task; initial states %s\n",
               static_cast<unsigned long long>(report.seed),
               static_cast<unsigned long long>(report.seed + report.episodes_per_task - 1),
               report.seed_check.summary().c_str());
}

void write_report_json(const std::string& path, const EvalReport& report) {
  report::write(path, to_report(report));
}

}  // namespace fdp::sim
