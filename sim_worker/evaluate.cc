#include "sim_worker/evaluate.h"

#include <algorithm>
#include <map>

#include "common/atomic_file.h"
#include "common/confidence.h"
#include "common/error.h"
#include "common/json.h"
#include "sim_worker/chunking.h"
#include "sim_worker/task.h"

namespace fdp::sim {

int TaskReport::successes() const {
  int n = 0;
  for (const auto& e : episodes) n += e.success;
  return n;
}

double TaskReport::success_rate() const {
  return episodes.empty() ? 0.0 : static_cast<double>(successes()) / episodes.size();
}

double TaskReport::mean_length() const {
  if (episodes.empty()) return 0;
  double s = 0;
  for (const auto& e : episodes) s += e.success ? e.first_success_step : e.length;
  return s / episodes.size();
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
  for (const auto& task : tasks) {
    const auto& seeds = evaluated.at(task->name());
    BatchOptions bo;
    bo.threads = options.threads;
    bo.on_result = options.on_episode;
    bo.width = options.width;
    bo.height = options.height;
    bo.camera = options.camera;
    TaskReport tr;
    tr.task = task->name();
    tr.task_id = task->task_id();
    tr.episodes = run_episodes(task, executing_first(make_policy, options.execute), seeds, bo);
    report.tasks.push_back(std::move(tr));
  }
  return report;
}

namespace {
std::map<std::string, std::pair<int, int>> per_tag(const TaskReport& t) {
  std::map<std::string, std::pair<int, int>> per;  // tag -> (successes, episodes)
  for (const auto& e : t.episodes) {
    per[e.tag].first += e.success;
    per[e.tag].second++;
  }
  return per;
}
}  // namespace

void print_report(std::FILE* out, const EvalReport& report) {
  for (const auto& t : report.tasks) {
    const int n = static_cast<int>(t.episodes.size());
    const auto [lo, hi] = wilson_interval(t.successes(), n);
    std::fprintf(out, "%-22s success %3d/%-3d (%5.1f%%, 95%% CI %3.0f-%3.0f%%)  mean length %6.1f",
                 t.task.c_str(), t.successes(), n, 100.0 * t.success_rate(), 100 * lo, 100 * hi,
                 t.mean_length());
    for (const auto& kv : per_tag(t))
      if (!kv.first.empty())
        std::fprintf(out, "  %s %d/%d", kv.first.c_str(), kv.second.first, kv.second.second);
    std::fprintf(out, "\n");
  }
  if (report.tasks.size() > 1)
    std::fprintf(out, "%-22s success %3d/%-3d (%5.1f%%)\n", "all", report.successes(),
                 report.episodes(), 100.0 * report.successes() / std::max(report.episodes(), 1));
  std::fprintf(out, "seeds %llu..%llu per task; initial states %s\n",
               static_cast<unsigned long long>(report.options.seed),
               static_cast<unsigned long long>(report.options.seed + report.options.episodes - 1),
               report.seed_check.summary().c_str());
}

std::string report_json(const EvalReport& report) {
  json::Array jtasks;
  for (const auto& t : report.tasks) {
    json::Array jeps;
    for (const auto& e : t.episodes) {
      json::Object o;
      o.add_int("seed", static_cast<long long>(e.seed));
      o.add_string("tag", e.tag);
      o.add_bool("success", e.success);
      o.add_int("length", e.success ? e.first_success_step : e.length);
      jeps.add_raw(o.str());
    }
    json::Object jper;
    for (const auto& kv : per_tag(t)) {
      json::Object js;
      js.add_int("episodes", kv.second.second);
      js.add_int("successes", kv.second.first);
      jper.add_raw(kv.first, js.str());
    }
    json::Object jt;
    jt.add_string("task", t.task);
    jt.add_int("task_id", t.task_id);
    jt.add_int("episodes", static_cast<long long>(t.episodes.size()));
    jt.add_int("successes", t.successes());
    jt.add_double("success_rate", t.success_rate());
    const auto [lo, hi] = wilson_interval(t.successes(), static_cast<long>(t.episodes.size()));
    jt.add_double("ci95_low", lo);
    jt.add_double("ci95_high", hi);
    jt.add_double("mean_length", t.mean_length());
    jt.add_raw("per_tag", jper.str());
    jt.add_raw("episodes_detail", jeps.str());
    jtasks.add_raw(jt.str());
  }
  json::Object root;
  root.add_string("policy", report.options.policy_name);
  root.add_string("policy_detail", report.options.policy_detail);
  root.add_int("seed", static_cast<long long>(report.options.seed));
  root.add_int("episodes_per_task", report.options.episodes);
  root.add_int("execute", report.options.execute);
  root.add_int("successes", report.successes());
  root.add_int("episodes", report.episodes());
  root.add_double("success_rate",
                  static_cast<double>(report.successes()) / std::max(report.episodes(), 1));
  report.seed_check.add_to(root);
  json::Object metrics;
  for (const auto& [name, value] : report.metrics) metrics.add_double(name, value);
  root.add_raw("metrics", metrics.str());
  root.add_raw("tasks", jtasks.str());
  return root.str();
}

void write_report_json(const std::string& path, const EvalReport& report) {
  files::write_atomically(path, report_json(report) + "\n", "evaluation report");
}

}  // namespace fdp::sim
