#include "deploy/ctl/commands.h"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <thread>

#include "common/error.h"
#include "common/log.h"
#include "common/process_info.h"
#include "deploy/launcher/binaries.h"
#include "deploy/launcher/substitute.h"

namespace fdp::ctl {
namespace tp = fdp::transport;
namespace {

const char* state_name(tp::ComponentState s) {
  switch (s) {
    case tp::ComponentState::kStarting:
      return "starting";
    case tp::ComponentState::kServing:
      return "serving";
    case tp::ComponentState::kDraining:
      return "draining";
    default:
      return "?";
  }
}

// Sends `command` for `component` until `done()` holds or `timeout` passes. Commands go on a
// volatile topic, and a reader of the target that has not matched our writer yet would miss a
// single send; every command here is idempotent, so it is repeated each second.
bool send_until(GraphMonitor& monitor, tp::Command command, int64_t component,
                const std::function<bool()>& done, std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (true) {
    monitor.send(command, static_cast<int32_t>(component));
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        until - std::chrono::steady_clock::now());
    if (monitor.wait_until(done, std::min(left, std::chrono::milliseconds(1000)))) return true;
    if (std::chrono::steady_clock::now() >= until) return false;
  }
}

}  // namespace

json::Json status_snapshot(GraphMonitor& monitor, std::chrono::milliseconds listen) {
  monitor.request_status();
  std::this_thread::sleep_for(listen);
  const auto components = monitor.components();
  const auto routers = monitor.statistics("router");
  // Reply times per component as the (first) router measures them.
  const StatsView* router = routers.empty() ? nullptr : &routers.begin()->second;
  auto stats_list = [](const std::map<std::string, StatsView>& by_id, const char* only_with) {
    json::Json list = json::Json::array();
    for (const auto& [id, s] : by_id) {
      if (only_with && !s.values.count(only_with)) continue;
      json::Json values = json::Json::object();
      for (const auto& [k, v] : s.values) values[k] = json::finite(v);
      list.push_back({{"id", id}, {"statistics", std::move(values)}});
    }
    return list;
  };
  int64_t live = 0;
  json::Json comps = json::Json::array();
  for (const auto& [i, c] : components) {
    live += c.present && c.alive;
    const auto& a = c.announcement;
    json::Json reply_p50 = nullptr, reply_p90 = nullptr;
    if (router) {
      const double p50 = router->value(fmt::format("component.{}.reply_p50_us", i));
      if (p50 >= 0) {
        reply_p50 = p50;
        reply_p90 = json::finite(router->value(fmt::format("component.{}.reply_p90_us", i)));
      }
    }
    comps.push_back({{"index", i},
                     {"state", !c.present ? "gone"
                               : !c.alive ? "lost"
                                          : state_name(a.state)},
                     {"actor", a.actor_id},
                     {"host", a.host},
                     {"pid", a.pid},
                     {"architecture", fmt::format("{:016x}", a.architecture_hash)},
                     {"parameter_version", a.parameter_version},
                     {"frozen", a.frozen},
                     {"reply_p50_us", reply_p50},
                     {"reply_p90_us", reply_p90}});
  }
  const auto& options = monitor.participant().options();
  return {{"schema", "fdp.status"},
          {"schema_version", 1},
          {"domain", monitor.participant().domain()},
          {"topic_prefix", options.topic_prefix},
          {"partition", options.partition},
          {"listened_ms", listen.count()},
          {"live_components", live},
          {"components", std::move(comps)},
          {"routers", stats_list(routers, nullptr)},
          {"actors", stats_list(monitor.statistics("actor"), nullptr)},
          {"workers", stats_list(monitor.statistics("sim"), "episodes_done")}};
}

namespace {
double stat(const json::Json& entry, const char* name) {
  const auto& s = entry["statistics"];
  auto it = s.find(name);
  return it == s.end() || !it->is_number() ? 0.0 : it->get<double>();
}
}  // namespace

void print_status(const json::Json& st, std::FILE* out) {
  const bool empty = st["components"].empty() && st["routers"].empty() && st["actors"].empty() &&
                     st["workers"].empty();
  if (empty) {
    std::fprintf(out,
                 "nothing answered on domain %d, topic prefix '%s'%s in %lld ms: no graph there "
                 "(check --domain / FDP_DDS_DOMAIN, --topic-prefix and --dds-profile)\n",
                 st["domain"].get<int>(), st["topic_prefix"].get<std::string>().c_str(),
                 st["partition"].get<std::string>().empty()
                     ? ""
                     : (", partition '" + st["partition"].get<std::string>() + "'").c_str(),
                 st["listened_ms"].get<long long>());
    return;
  }
  std::fprintf(out, "components: %lld live on domain %d\n", st["live_components"].get<long long>(),
               st["domain"].get<int>());
  std::fprintf(out, "  %3s  %-9s %-26s %-14s %7s %-16s %8s %6s %14s\n", "idx", "state", "actor",
               "host", "pid", "architecture", "version", "frozen", "reply p50/p90");
  for (const auto& c : st["components"]) {
    const std::string reply =
        c["reply_p50_us"].is_null()
            ? "-"
            : fmt::format("{:.0f}/{:.0f} us", c["reply_p50_us"].get<double>(),
                          c["reply_p90_us"].is_null() ? 0.0 : c["reply_p90_us"].get<double>());
    std::fprintf(out, "  %3lld  %-9s %-26s %-14s %7u %-16s %8llu %6s %14s\n",
                 c["index"].get<long long>(), c["state"].get<std::string>().c_str(),
                 c["actor"].get<std::string>().c_str(), c["host"].get<std::string>().c_str(),
                 c["pid"].get<unsigned>(), c["architecture"].get<std::string>().c_str(),
                 c["parameter_version"].get<unsigned long long>(),
                 c["frozen"].get<bool>() ? "yes" : "no", reply.c_str());
  }
  std::fprintf(out, "routers: %zu\n", st["routers"].size());
  for (const auto& r : st["routers"]) {
    std::fprintf(out,
                 "  %s: %ld/%ld live components, requests %.0f (ok %.0f, degraded %.0f, failed "
                 "%.0f, bad %.0f), requests per step p50 %.0f max %.0f, joined in flight %.0f, "
                 "latency p50 %.2f p90 %.2f p99 %.2f ms, peak RSS %.0f MB\n",
                 r["id"].get<std::string>().c_str(), long(stat(r, "live_components")),
                 long(stat(r, "num_components")), stat(r, "requests"), stat(r, "replies_ok"),
                 stat(r, "degraded"), stat(r, "failed"), stat(r, "bad_requests"),
                 stat(r, "batch_size_p50"), stat(r, "batch_size_max"), stat(r, "joined_in_flight"),
                 stat(r, "latency_p50_us") / 1000, stat(r, "latency_p90_us") / 1000,
                 stat(r, "latency_p99_us") / 1000, stat(r, "peak_rss_mb"));
  }
  std::fprintf(out, "actors reporting statistics: %zu\n", st["actors"].size());
  for (const auto& a : st["actors"]) {
    std::fprintf(out, "  %s: %.0f score requests, compute p50 %.0f us, version %.0f, %.0f MB\n",
                 a["id"].get<std::string>().c_str(), stat(a, "score_requests"),
                 stat(a, "compute_p50_us"), stat(a, "parameter_version"), stat(a, "peak_rss_mb"));
  }
  std::fprintf(out, "simulation workers: %zu\n", st["workers"].size());
  for (const auto& w : st["workers"]) {
    std::fprintf(out, "  %s: %s, %.0f queued, %.0f episodes done, %.0f failed, %.0f MB\n",
                 w["id"].get<std::string>().c_str(), stat(w, "busy") > 0 ? "busy" : "idle",
                 stat(w, "queued"), stat(w, "episodes_done"), stat(w, "episodes_failed"),
                 stat(w, "peak_rss_mb"));
  }
}

int set_frozen(GraphMonitor& monitor, int64_t component, bool frozen,
               std::chrono::milliseconds timeout) {
  const char* what = frozen ? "frozen" : "unfrozen";
  if (!monitor.wait_until([&] { return monitor.component(component).has_value(); },
                          std::chrono::seconds(3))) {
    std::fprintf(stderr, "component %ld: no actor announces it on domain %d\n", long(component),
                 monitor.participant().domain());
    return 1;
  }
  const bool ok = send_until(
      monitor, frozen ? tp::Command::kFreeze : tp::Command::kUnfreeze, component,
      [&] {
        auto c = monitor.component(component);
        return c && c->present && c->announcement.frozen == frozen;
      },
      timeout);
  auto c = monitor.component(component);
  if (!ok) {
    std::fprintf(stderr, "component %ld: not announced %s within %lld ms (actor %s)\n",
                 long(component), what, static_cast<long long>(timeout.count()),
                 c ? c->announcement.actor_id.c_str() : "?");
    return 1;
  }
  std::printf("component %ld %s (actor %s); the learner %s its updates\n", long(component), what,
              c->announcement.actor_id.c_str(), frozen ? "stops" : "resumes");
  return 0;
}

int remove_component(GraphMonitor& monitor, int64_t component, std::chrono::milliseconds timeout) {
  if (!monitor.wait_until(
          [&] {
            auto c = monitor.component(component);
            return c && c->present;
          },
          std::chrono::seconds(3))) {
    std::fprintf(stderr, "component %ld: no actor announces it on domain %d\n", long(component),
                 monitor.participant().domain());
    return 1;
  }
  const auto actor = monitor.component(component)->announcement.actor_id;
  if (!send_until(
          monitor, tp::Command::kShutdown, component,
          [&] {
            auto c = monitor.component(component);
            return !c || !c->present || !c->alive;
          },
          timeout)) {
    std::fprintf(stderr, "component %ld (%s) still announced after %lld ms\n", long(component),
                 actor.c_str(), static_cast<long long>(timeout.count()));
    return 1;
  }
  std::printf("component %ld removed: %s drained and left; the router renormalises over the rest\n",
              long(component), actor.c_str());
  return 0;
}

int add_component(GraphMonitor& monitor, const AddComponent& r, std::chrono::milliseconds timeout) {
  const std::string binary = r.actor_binary.empty()
                                 ? launch::resolve_binary("fdp_actor", {}, "fdp_actor")
                                 : r.actor_binary;
  std::vector<std::string> argv = {binary, "--checkpoint", r.checkpoint, "--component",
                                   std::to_string(r.component)};
  if (r.await_parameters) {
    argv.insert(argv.end(), {"--await-parameters", "--source", std::to_string(r.source)});
  }
  argv.insert(argv.end(), r.transport.begin(), r.transport.end());
  std::string line;
  for (const auto& a : argv) line += (line.empty() ? "" : " ") + launch::shell_quote(a);
  if (!r.host.empty() && r.host != process::hostname()) {
    std::printf("run on %s:\n  %s\n", r.host.c_str(), line.c_str());
    return 0;
  }
  const std::string log =
      r.log_file.empty() ? fmt::format("fdp_actor_{}.log", r.component) : r.log_file;
  // Built before the fork: this process runs DDS threads, and its child may only call
  // async-signal-safe functions until it execs (an allocation there can wait forever on a lock
  // a thread held at the fork; once, under ASan, the actor never started).
  std::vector<char*> args;
  for (auto& a : argv) args.push_back(a.data());
  args.push_back(nullptr);
  const pid_t pid = fork();
  if (pid < 0) fail("add-component: fork failed");
  if (pid == 0) {
    setsid();  // outlives fdp_ctl, not in its terminal's process group
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
      close(fd);
    }
    execv(args[0], args.data());
    _exit(127);
  }
  std::printf("started %s (pid %d, log %s)\n", line.c_str(), pid, log.c_str());
  const auto want =
      r.await_parameters ? tp::ComponentState::kStarting : tp::ComponentState::kServing;
  int status = 0;
  bool exited = false;
  const bool ok = monitor.wait_until(
      [&] {
        if (!exited && waitpid(pid, &status, WNOHANG) == pid) exited = true;
        auto c = monitor.component(r.component);
        return exited || (c && c->present && c->announcement.pid == uint32_t(pid) &&
                          c->announcement.state == want);
      },
      timeout);
  if (exited) {
    std::fprintf(stderr, "fdp_actor exited with status %d; see %s\n",
                 WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status), log.c_str());
    return 1;
  }
  if (!ok) {
    std::fprintf(stderr, "component %ld: pid %d not announced %s within %lld ms; see %s\n",
                 long(r.component), pid, r.await_parameters ? "starting" : "serving",
                 static_cast<long long>(timeout.count()), log.c_str());
    return 1;
  }
  std::printf("component %ld %s (pid %d)\n", long(r.component),
              r.await_parameters ? "announced; it serves once the learner streams its version"
                                 : "serving; the router uses it from its next batch",
              pid);
  return 0;
}

}  // namespace fdp::ctl
