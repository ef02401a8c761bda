#include "deploy/ctl/eval_coordinator.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>

#include "common/atomic_file.h"
#include "common/confidence.h"
#include "common/error.h"
#include "common/log.h"
#include "common/log_limit.h"
#include "common/process_info.h"

namespace fdp::ctl {
namespace tp = fdp::transport;
using Clock = std::chrono::steady_clock;
namespace {
auto logger() { return log::get("ctl"); }

struct Worker {
  bool alive = false;
  std::optional<uint64_t> running;  // episode index
  Clock::time_point since, sent;    // when it got it, when the request was last written
  tp::EpisodeRequest request;       // the one it runs
};
// A worker idle in a heartbeat this long after a request was written never got it (its reader
// had not matched our writer yet): the request is written again.
constexpr std::chrono::milliseconds kLostRequest{2500};
// Results waiting between two passes of the loop (50 ms apart): a peer's flood beyond this is
// dropped and counted as refused, so it cannot grow the coordinator (each may carry a film).
constexpr size_t kMaxInbox = 256;

// Why a peer's result cannot be the answer to episode `e`, or "".
std::string mismatch(const tp::EpisodeResult& r, const EpisodeOutcome& e) {
  if (auto why = tp::id_problem("worker_id", r.worker_id); !why.empty()) return why;
  if (r.task_name != e.task || r.seed != e.seed)
    return fmt::format("it names task '{}' seed {}, the episode is '{}' seed {}",
                       r.task_name.substr(0, 64), r.seed, e.task, e.seed);
  if (r.attempt >= e.attempts)
    return fmt::format("attempt {} was never sent (attempts: {})", r.attempt, e.attempts);
  if (!r.video.empty() && !e.filmed) return "it carries a film nobody asked for";
  return "";
}

// A film is written only if it is within bounds and an mp4 (an ISO BMFF 'ftyp' box first).
std::string film_problem(const std::vector<uint8_t>& v) {
  if (v.empty()) return "no film came with the result";
  if (v.size() > tp::kMaxEpisodeVideoBytes)
    return fmt::format("film of {} bytes exceeds the limit of {}", v.size(),
                       tp::kMaxEpisodeVideoBytes);
  if (v.size() < 8 || std::string(v.begin() + 4, v.begin() + 8) != "ftyp")
    return fmt::format("film of {} bytes is not an mp4 (no 'ftyp' box)", v.size());
  return "";
}

std::string film_name(const EpisodeOutcome& e) {
  std::string name = e.task;
  for (auto& ch : name)
    if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '-' && ch != '_') ch = '_';
  return fmt::format("{}_seed{}.mp4", name, e.seed);
}

void keep_film(const tp::EpisodeResult& r, EpisodeOutcome& e, const std::string& dir) {
  if (const auto why = film_problem(r.video); !why.empty()) {
    logger()->warn("episode {} ({} seed {}) from {}: {}", e.index, e.task, e.seed, r.worker_id,
                   why);
    return;
  }
  const auto path = (std::filesystem::path(dir) / film_name(e)).string();
  try {
    files::write_atomically(
        path, std::string_view(reinterpret_cast<const char*>(r.video.data()), r.video.size()),
        "episode film");
    e.video = path;
  } catch (const std::exception& ex) {
    logger()->error("episode {} ({} seed {}): {}", e.index, e.task, e.seed, ex.what());
  }
}
}  // namespace

bool EvalOutcome::complete() const {
  return std::all_of(episodes.begin(), episodes.end(), [](const auto& e) { return e.done; });
}

EvalOutcome run_evaluation(GraphMonitor& monitor, const EvalPlan& plan,
                           const EvalSettings& settings) {
  if (plan.tasks.empty()) fail("eval: no task given");
  if (plan.episodes <= 0) fail("eval: --episodes must be positive, got {}", plan.episodes);
  if (!plan.video_dir.empty()) {
    if (plan.videos < 0) fail("eval: --videos must be >= 0, got {}", plan.videos);
    if (!tp::film_size_ok(plan.video_width, plan.video_height))
      fail("eval: --video-size {}x{}: each side must be in 1..{}", plan.video_width,
           plan.video_height, tp::kMaxEpisodeVideoSide);
    std::error_code ec;
    std::filesystem::create_directories(plan.video_dir, ec);
    if (ec || !std::filesystem::is_directory(plan.video_dir))
      fail("eval: --video-dir {}: cannot create the directory ({})", plan.video_dir,
           ec ? ec.message() : "a file is in the way");
  }
  EvalOutcome out;
  // Unique across runs of this process too: results of an earlier evaluation are not ours.
  out.eval_id = fmt::format("{}-{}", process::make_id("eval"),
                            std::chrono::duration_cast<std::chrono::milliseconds>(
                                std::chrono::system_clock::now().time_since_epoch())
                                .count());
  std::map<std::string, std::vector<uint64_t>> evaluated;
  for (size_t t = 0; t < plan.tasks.size(); ++t) {
    for (int k = 0; k < plan.episodes; ++k) {
      EpisodeOutcome e;
      e.index = out.episodes.size();
      e.task = plan.tasks[t];
      e.seed = plan.seed + static_cast<uint64_t>(k);
      e.filmed = !plan.video_dir.empty() && k < plan.videos;
      evaluated[e.task].push_back(e.seed);
      out.episodes.push_back(e);
    }
  }
  out.seed_check = data::check_seeds(plan.trained_on, evaluated);
  data::warn_unless_held_out(out.seed_check);
  auto& participant = monitor.participant();
  auto requests = participant.create_writer<tp::EpisodeRequest>();
  std::mutex mu;
  std::deque<tp::EpisodeResult> inbox;
  uint64_t overflowed = 0;  // results a flood pushed past kMaxInbox (under mu)
  log::Limit refused_log;   // refused results: a peer can send them at will
  tp::ReaderCallbacks<tp::EpisodeResult> cb;
  cb.on_data = [&](const tp::EpisodeResult& r, const tp::SampleInfo& info) {
    if (!info.valid_data || r.eval_id != out.eval_id) return;
    std::lock_guard<std::mutex> lock(mu);
    if (inbox.size() >= kMaxInbox) {
      ++overflowed;  // a true result lost here is recovered: its idle worker gets it again
      return;
    }
    inbox.push_back(r);
  };
  auto results = participant.create_reader<tp::EpisodeResult>(cb);

  std::deque<uint64_t> pending;
  for (const auto& e : out.episodes) pending.push_back(e.index);
  std::map<std::string, Worker> workers;
  std::set<std::string> used;
  size_t counted = 0;
  const auto start = Clock::now();
  auto none_since = start;
  auto requeue = [&](uint64_t index, const std::string& why) {
    auto& e = out.episodes[index];
    if (e.done) return;
    // An episode that keeps losing its worker (one that crashes it, or hangs) is not run
    // forever: after max_attempts it is counted as a failure that never ran, with the reason.
    if (e.attempts >= static_cast<uint32_t>(settings.max_attempts)) {
      e.done = true;
      e.error = fmt::format("gave up after {} attempts: {}", e.attempts, why);
      ++counted;
      logger()->error("episode {} ({} seed {}): {}", index, e.task, e.seed, e.error);
      if (settings.progress) settings.progress(counted, out.episodes.size());
      return;
    }
    out.episodes[index].rerun = true;
    ++out.reassigned;
    pending.push_front(index);
    logger()->warn("episode {} ({} seed {}) re-run: {}", index, out.episodes[index].task,
                   out.episodes[index].seed, why);
  };

  while (counted < out.episodes.size()) {
    const auto now = Clock::now();
    // Who is there: simulation workers' heartbeats.
    for (const auto& [id, s] : monitor.statistics("sim")) {
      if (!s.values.count("episodes_done")) continue;  // not an episode worker
      auto& w = workers[id];
      const bool alive = now - s.heard < settings.worker_timeout;
      if (alive && !w.alive) logger()->info("worker {} available", id);
      if (!alive && w.alive) {
        logger()->warn(
            "worker {} lost (unheard for {} ms)", id,
            std::chrono::duration_cast<std::chrono::milliseconds>(now - s.heard).count());
        if (w.running) requeue(*w.running, "worker " + id + " lost");
        w.running.reset();
      }
      w.alive = alive;
      if (alive && w.running && s.heard - w.sent > kLostRequest && s.value("busy", 1) == 0 &&
          s.value("queued", 1) == 0) {
        logger()->info("worker {} idle: episode {} sent again", id, *w.running);
        requests.write(w.request);
        w.sent = now;
      }
    }
    // Results.
    std::deque<tp::EpisodeResult> got;
    {
      std::lock_guard<std::mutex> lock(mu);
      got.swap(inbox);
      out.refused += overflowed;
      overflowed = 0;
    }
    for (const auto& r : got) {
      if (r.episode_index >= out.episodes.size()) continue;
      auto& e = out.episodes[r.episode_index];
      if (const auto why = mismatch(r, e); !why.empty()) {
        ++out.refused;
        if (auto n = refused_log.admit())
          logger()->warn("result for episode {} from {} refused: {}{}", r.episode_index,
                         r.worker_id.substr(0, 64), why, log::left_out(*n));
        continue;
      }
      auto wit = workers.find(r.worker_id);
      if (wit != workers.end() && wit->second.running == r.episode_index)
        wit->second.running.reset();
      if (e.done) {
        ++out.duplicates;
        continue;
      }
      if (!r.error.empty()) {
        e.error = tp::bounded_error(r.error);  // it goes into the report
        if (e.attempts >= static_cast<uint32_t>(settings.max_attempts)) {
          e.done = true;  // counted, as a failure that never ran
          ++counted;
          logger()->error("episode {} ({}): gave up after {} attempts: {}", e.index, e.task,
                          e.attempts, e.error);
        } else {
          requeue(e.index, "worker " + r.worker_id + ": " + e.error);
        }
        continue;
      }
      e.done = true;
      e.error.clear();
      e.success = r.success;
      e.steps = r.steps;
      e.total_reward = r.total_reward;
      e.task_id = r.task_id;
      e.worker = r.worker_id;
      if (e.filmed) keep_film(r, e, plan.video_dir);
      ++counted;
      if (settings.progress) settings.progress(counted, out.episodes.size());
    }
    // Episodes that take too long are run elsewhere as well (the first result counts).
    for (auto& [id, w] : workers) {
      if (w.running && now - w.since > settings.episode_timeout) {
        requeue(*w.running, "worker " + id + " exceeded the episode timeout");
        w.running.reset();
      }
    }
    // Assign: one episode per idle live worker.
    bool any_alive = false;
    for (auto& [id, w] : workers) {
      if (!w.alive) continue;
      any_alive = true;
      while (!w.running && !pending.empty()) {
        const uint64_t index = pending.front();
        pending.pop_front();
        auto& e = out.episodes[index];
        if (e.done) continue;
        if (requests.matched_count() == 0) requests.wait_for_matched(1, std::chrono::seconds(2));
        tp::EpisodeRequest req;
        req.eval_id = out.eval_id;
        req.worker_id = id;
        req.episode_index = index;
        req.attempt = e.attempts++;
        req.task_name = e.task;
        req.seed = e.seed;
        req.top_k = plan.top_k;
        if (e.filmed) {
          req.video_width = plan.video_width;
          req.video_height = plan.video_height;
        }
        requests.write(req);
        w.running = index;
        w.since = w.sent = now;
        w.request = req;
        used.insert(id);
      }
    }
    if (any_alive) {
      none_since = now;
    } else if (now - none_since > settings.wait_for_workers) {
      logger()->error("eval {}: no simulation worker alive for {} s; {} of {} episodes counted",
                      out.eval_id,
                      std::chrono::duration_cast<std::chrono::seconds>(now - none_since).count(),
                      counted, out.episodes.size());
      break;
    }
    if (counted < out.episodes.size()) {
      monitor.wait_until(
          [&] {
            std::lock_guard<std::mutex> lock(mu);
            return !inbox.empty();
          },
          std::chrono::milliseconds(50));
    }
  }
  out.workers.assign(used.begin(), used.end());
  out.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return out;
}

report::EvalReport to_report(const EvalOutcome& o, const EvalPlan& plan) {
  report::EvalReport r;
  r.evaluator = "fdp_ctl eval";
  r.policy = "router";
  r.policy_detail = plan.top_k ? fmt::format("top-{}", plan.top_k) : "";
  r.seed = plan.seed;
  r.episodes_per_task = plan.episodes;
  r.seed_check = o.seed_check;
  r.distributed =
      report::Distributed{o.eval_id, o.seconds, o.workers, o.reassigned, o.duplicates, o.refused};
  // Episodes are grouped by task, in the plan's order.
  std::vector<report::Episode> eps;
  std::string task;
  uint32_t task_id = 0;
  auto flush = [&] {
    if (!task.empty())
      r.tasks.push_back(report::TaskResult::from(task, int(task_id), std::move(eps)));
    eps.clear();
  };
  for (const auto& e : o.episodes) {
    if (e.task != task) {
      flush();
      task = e.task;
      task_id = e.task_id;
    }
    report::Episode re;
    re.index = e.index;
    re.seed = e.seed;
    re.success = e.success;
    re.steps = e.steps;
    re.total_reward = e.total_reward;
    re.worker = e.worker;
    re.attempts = e.attempts;
    re.rerun = e.rerun;
    re.video = e.video;
    re.error = !e.error.empty() ? e.error : e.done ? "" : "not run";
    if (e.done && e.error.empty()) task_id = e.task_id;
    eps.push_back(std::move(re));
  }
  flush();
  return r;
}

void print_table(std::FILE* f, const EvalOutcome& o, const EvalPlan& plan) {
  const auto r = to_report(o, plan);
  std::fprintf(f, "%-24s %9s %9s %8s %17s %10s\n", "task", "episodes", "successes", "rate",
               "95% CI (Wilson)", "mean steps");
  for (const auto& t : r.tasks) {
    const auto [lo, hi] = t.ci95();
    std::fprintf(f, "%-24s %9lld %9lld %7.1f%% %7.1f%% - %5.1f%% %10.1f%s\n", t.task.c_str(),
                 static_cast<long long>(t.episodes), static_cast<long long>(t.successes),
                 100.0 * t.success_rate(), 100 * lo, 100 * hi, t.mean_steps,
                 t.not_run ? fmt::format("  ({} not run)", t.not_run).c_str() : "");
  }
  const long n = long(r.episodes()), s = long(r.successes());
  const auto [lo, hi] = wilson_interval(s, n);
  std::fprintf(f, "%-24s %9ld %9ld %7.1f%% %7.1f%% - %5.1f%%\n", "all", n, s,
               n ? 100.0 * s / n : 0.0, 100 * lo, 100 * hi);
  std::vector<uint64_t> rerun;
  for (const auto& e : o.episodes)
    if (e.rerun) rerun.push_back(e.index);
  std::fprintf(f, "%zu workers, %.1f s; %zu episodes re-run%s%s, %llu duplicate results ignored\n",
               o.workers.size(), o.seconds, rerun.size(), rerun.empty() ? "" : ": ",
               fmt::format("{}", fmt::join(rerun, ", ")).c_str(),
               static_cast<unsigned long long>(o.duplicates));
  if (o.refused)
    std::fprintf(f, "%llu results refused (wrong task, seed or attempt: see the log)\n",
                 static_cast<unsigned long long>(o.refused));
  for (const auto& e : o.episodes) {
    if (!e.filmed || !e.done || !e.error.empty()) continue;
    std::fprintf(f, "film of %s seed %llu (%s): %s\n", e.task.c_str(),
                 static_cast<unsigned long long>(e.seed), e.success ? "success" : "failure",
                 e.video.empty() ? "none came (see the log)" : e.video.c_str());
  }
  std::fprintf(f, "initial states %s\n", o.seed_check.summary().c_str());
}

void write_json(const std::string& path, const EvalOutcome& o, const EvalPlan& plan) {
  report::write(path, to_report(o, plan));
}

}  // namespace fdp::ctl
