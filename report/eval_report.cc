#include "report/eval_report.h"

#include <fmt/format.h>

#include <tuple>

#include "common/confidence.h"
#include "common/error.h"

namespace fdp::report {

TaskResult TaskResult::from(std::string task, int task_id, std::vector<Episode> episodes) {
  TaskResult t;
  t.task = std::move(task);
  t.task_id = task_id;
  double steps = 0;
  for (const auto& e : episodes) {
    if (!e.ran()) {
      ++t.not_run;
      continue;
    }
    ++t.episodes;
    t.successes += e.success;
    steps += double(e.steps);
    auto& [n, s] = t.per_tag[e.tag];
    ++n;
    s += e.success;
  }
  t.mean_steps = t.episodes ? steps / double(t.episodes) : 0.0;
  t.detail = std::move(episodes);
  return t;
}

bool operator==(const Episode& a, const Episode& b) {
  return std::tie(a.index, a.seed, a.tag, a.success, a.steps, a.total_reward, a.worker, a.attempts,
                  a.rerun, a.error, a.video) == std::tie(b.index, b.seed, b.tag, b.success, b.steps,
                                                         b.total_reward, b.worker, b.attempts,
                                                         b.rerun, b.error, b.video);
}

bool operator==(const TaskResult& a, const TaskResult& b) {
  return std::tie(a.task, a.task_id, a.episodes, a.successes, a.not_run, a.mean_steps, a.per_tag,
                  a.detail) == std::tie(b.task, b.task_id, b.episodes, b.successes, b.not_run,
                                        b.mean_steps, b.per_tag, b.detail);
}

bool operator==(const Distributed& a, const Distributed& b) {
  return std::tie(a.eval_id, a.seconds, a.workers, a.reassigned, a.duplicates, a.refused) ==
         std::tie(b.eval_id, b.seconds, b.workers, b.reassigned, b.duplicates, b.refused);
}

std::pair<double, double> TaskResult::ci95() const { return wilson_interval(successes, episodes); }

int64_t EvalReport::successes() const {
  int64_t n = 0;
  for (const auto& t : tasks) n += t.successes;
  return n;
}

int64_t EvalReport::episodes() const {
  int64_t n = 0;
  for (const auto& t : tasks) n += t.episodes;
  return n;
}

using json::Json;

json::Json to_json(const EvalReport& r) {
  Json j = {{"schema", kSchema},
            {"schema_version", kSchemaVersion},
            {"evaluator", r.evaluator},
            {"policy", r.policy},
            {"policy_detail", r.policy_detail},
            {"seed", r.seed},
            {"episodes_per_task", r.episodes_per_task},
            {"execute", r.execute},
            {"successes", r.successes()},
            {"episodes", r.episodes()},
            {"success_rate", r.episodes() ? double(r.successes()) / double(r.episodes()) : 0.0}};
  const auto& sc = r.seed_check;
  j["held_out"] = !sc.known ? Json(nullptr) : Json(sc.overlapping() == 0);
  j["training_sources"] = sc.sources;
  j["overlapping_seeds"] = Json::object();
  for (const auto& [task, seeds] : sc.overlap) j["overlapping_seeds"][task] = seeds;
  j["metrics"] = Json::object();
  for (const auto& [name, value] : r.metrics) j["metrics"][name] = json::finite(value);
  if (r.distributed) {
    const auto& d = *r.distributed;
    j["distributed"] = {{"eval_id", d.eval_id},       {"seconds", json::finite(d.seconds)},
                        {"workers", d.workers},       {"reassigned", d.reassigned},
                        {"duplicates", d.duplicates}, {"refused", d.refused}};
  } else {
    j["distributed"] = nullptr;
  }
  j["tasks"] = Json::array();
  for (const auto& t : r.tasks) {
    const auto [lo, hi] = t.ci95();
    Json jt = {{"task", t.task},
               {"task_id", t.task_id},
               {"episodes", t.episodes},
               {"successes", t.successes},
               {"success_rate", t.success_rate()},
               {"ci95_low", lo},
               {"ci95_high", hi},
               {"mean_steps", json::finite(t.mean_steps)},
               {"not_run", t.not_run}};
    jt["per_tag"] = Json::object();
    for (const auto& [tag, ns] : t.per_tag)
      jt["per_tag"][tag] = {{"episodes", ns.first}, {"successes", ns.second}};
    jt["episodes_detail"] = Json::array();
    for (const auto& e : t.detail) {
      jt["episodes_detail"].push_back({{"index", e.index},
                                       {"seed", e.seed},
                                       {"tag", e.tag},
                                       {"success", e.success},
                                       {"steps", e.steps},
                                       {"total_reward", json::finite(e.total_reward)},
                                       {"worker", e.worker},
                                       {"attempts", e.attempts},
                                       {"rerun", e.rerun},
                                       {"error", e.error},
                                       {"video", e.video}});
    }
    j["tasks"].push_back(std::move(jt));
  }
  return j;
}

namespace {

// Reports written before the schema had a version (docs/results, experiment caches) name an
// episode's steps "length" and a task's mean "mean_length"; they are read as version 0.
Episode episode_from(const Json& e, int version, const std::string& where) {
  Episode out;
  out.index = json::get_or<uint64_t>(e, "index", 0, where);
  out.seed = json::get<uint64_t>(e, "seed", where);
  out.tag = json::get_or<std::string>(e, "tag", "", where);
  out.success = json::get<bool>(e, "success", where);
  out.steps =
      json::get<int64_t>(e, version == 0 && !e.contains("steps") ? "length" : "steps", where);
  out.total_reward = json::get_or<double>(e, "total_reward", 0.0, where);
  out.worker = json::get_or<std::string>(e, "worker", "", where);
  out.attempts = json::get_or<uint32_t>(e, "attempts", 1, where);
  out.rerun = json::get_or<bool>(e, "rerun", false, where);
  out.error = json::get_or<std::string>(e, "error", "", where);
  out.video = json::get_or<std::string>(e, "video", "", where);
  return out;
}

}  // namespace

EvalReport from_json(const json::Json& j, const std::string& where) {
  if (!j.is_object()) fail("{}: expected a JSON object, got {}", where, j.type_name());
  const int version = json::get_or<int>(j, "schema_version", 0, where);
  if (version > kSchemaVersion) {
    fail("{}: schema_version {} is newer than this build reads ({})", where, version,
         kSchemaVersion);
  }
  if (version > 0 && json::get<std::string>(j, "schema", where) != kSchema)
    fail("{}: \"schema\" is \"{}\", not \"{}\"", where, json::get<std::string>(j, "schema", where),
         kSchema);
  EvalReport r;
  r.evaluator = json::get_or<std::string>(j, "evaluator", "", where);
  r.policy = json::get_or<std::string>(j, "policy", "", where);
  r.policy_detail = json::get_or<std::string>(j, "policy_detail", "", where);
  r.seed = json::get_or<uint64_t>(j, "seed", 0, where);
  r.episodes_per_task = json::get_or<int>(j, "episodes_per_task", 0, where);
  r.execute = json::get_or<int>(j, "execute", 0, where);
  if (j.contains("held_out")) {
    r.seed_check.known = !j["held_out"].is_null();
    for (const auto& s : json::array(j, "training_sources", where, true)) {
      if (!s.is_string())
        fail("{}: \"training_sources\" holds a non-string {}", where, json::dump(s));
      r.seed_check.sources.push_back(s.get<std::string>());
    }
    if (j.contains("overlapping_seeds")) {
      const auto& ov = j["overlapping_seeds"];
      if (!ov.is_object()) fail("{}: \"overlapping_seeds\" must be an object", where);
      for (const auto& [task, seeds] : ov.items()) {
        const std::string w = fmt::format("{}, overlapping_seeds.{}", where, task);
        if (!seeds.is_array()) fail("{}: must be an array of seeds", w);
        auto& v = r.seed_check.overlap[task];
        for (const auto& s : seeds) {
          if (!s.is_number_unsigned()) fail("{}: {} is not a seed", w, json::dump(s));
          v.push_back(s.get<uint64_t>());
        }
      }
    }
  }
  if (j.contains("metrics")) {
    const auto& m = j["metrics"];
    if (!m.is_object()) fail("{}: \"metrics\" must be an object", where);
    for (const auto& [name, v] : m.items())
      r.metrics.emplace_back(name, json::get<double>(m, name, where + ", metrics"));
  }
  if (j.contains("distributed") && !j["distributed"].is_null()) {
    const auto& d = j["distributed"];
    const std::string w = where + ", distributed";
    Distributed out;
    out.eval_id = json::get<std::string>(d, "eval_id", w);
    out.seconds = json::get<double>(d, "seconds", w);
    for (const auto& s : json::array(d, "workers", w, true)) {
      if (!s.is_string()) fail("{}: \"workers\" holds a non-string {}", w, json::dump(s));
      out.workers.push_back(s.get<std::string>());
    }
    out.reassigned = json::get_or<uint64_t>(d, "reassigned", 0, w);
    out.duplicates = json::get_or<uint64_t>(d, "duplicates", 0, w);
    out.refused = json::get_or<uint64_t>(d, "refused", 0, w);
    r.distributed = std::move(out);
  } else if (j.contains("eval_id")) {  // version 0 of fdp_ctl eval
    Distributed out;
    out.eval_id = json::get<std::string>(j, "eval_id", where);
    out.seconds = json::get_or<double>(j, "seconds", 0.0, where);
    out.reassigned = json::get_or<uint64_t>(j, "reassigned", 0, where);
    out.duplicates = json::get_or<uint64_t>(j, "duplicates", 0, where);
    r.distributed = std::move(out);
  }
  const auto& tasks = json::array(j, "tasks", where);
  for (size_t i = 0; i < tasks.size(); ++i) {
    const auto& jt = tasks[i];
    const std::string w = fmt::format("{}, tasks[{}]", where, i);
    const auto name = json::get<std::string>(jt, "task", w);
    const std::string wt = fmt::format("{} ({})", w, name);
    std::vector<Episode> eps;
    const auto& detail = json::array(jt, "episodes_detail", wt, true);
    for (size_t k = 0; k < detail.size(); ++k)
      eps.push_back(
          episode_from(detail[k], version, fmt::format("{}, episodes_detail[{}]", wt, k)));
    TaskResult t = TaskResult::from(name, json::get_or<int>(jt, "task_id", 0, wt), std::move(eps));
    // The counts are what a reader plots: they must agree with the episodes listed.
    const auto episodes = json::get<int64_t>(jt, "episodes", wt);
    const auto successes = json::get<int64_t>(jt, "successes", wt);
    if (episodes < 0 || successes < 0 || successes > episodes)
      fail("{}: {} successes of {} episodes", wt, successes, episodes);
    if (version > 0 && !detail.empty() && (episodes != t.episodes || successes != t.successes)) {
      fail("{}: says {} successes of {} episodes, its episodes_detail {} of {}", wt, successes,
           episodes, t.successes, t.episodes);
    }
    if (detail.empty() || version == 0) {
      t.episodes = episodes;
      t.successes = successes;
      t.mean_steps = json::get_or<double>(jt, version == 0 ? "mean_length" : "mean_steps", 0.0, wt);
      t.not_run = json::get_or<int64_t>(jt, "not_run", 0, wt);
    }
    r.tasks.push_back(std::move(t));
  }
  return r;
}

void write(const std::string& path, const EvalReport& report) {
  json::write_atomically(path, to_json(report), "evaluation report");
}

EvalReport read(const std::string& path) {
  return from_json(json::read_file(path, "evaluation report"), "evaluation report " + path);
}

}  // namespace fdp::report
