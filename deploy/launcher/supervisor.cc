#include "deploy/launcher/supervisor.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/signalfd.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <map>
#include <memory>
#include <optional>

#include "common/bounded.h"
#include "common/error.h"
#include "common/log.h"
#include "deploy/launcher/substitute.h"
#include "transport/participant.h"

extern char** environ;

namespace fdp::launch {
namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

// A router's report older than this no longer counts for a live_components gate (it publishes
// every second).
constexpr milliseconds kStatisticsFresh{3000};
// How often gates on DDS statistics are looked at, and the wait for children's last output.
constexpr milliseconds kGatePoll{100};
constexpr milliseconds kDrainOutput{500};

std::string describe(int status) {
  if (WIFEXITED(status)) return fmt::format("status {}", WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return fmt::format("signal {}", WTERMSIG(status));
  return fmt::format("wait status {}", status);
}

int exit_code_of(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return 1;
}

double secs(Clock::duration d) {
  return std::chrono::duration_cast<std::chrono::duration<double>>(d).count();
}

}  // namespace

std::string CommandLine::text() const {
  std::string out;
  for (const auto& [k, v] : env) out += k + "=" + shell_quote(v) + " ";
  out += shell_quote(path);
  for (const auto& a : instance->args) out += " " + shell_quote(a);
  return out;
}

std::vector<CommandLine> plan(const GraphFile& graph, const LaunchOptions& options, bool strict) {
  graph.check_for_host(options.host);
  std::vector<CommandLine> out;
  for (const auto& p : graph.processes()) {
    for (const auto& in : p.instances) {
      if (!GraphFile::runs_on(in, options.host)) continue;
      CommandLine c;
      c.instance = &in;
      c.env = in.env;
      if (strict) {
        c.path = resolve_binary(in.binary, options.binaries, in.label);
      } else {
        c.path = find_binary(in.binary, options.binaries).value_or(in.binary);
      }
      out.push_back(std::move(c));
    }
  }
  return out;
}

struct Supervisor::State {
  enum class Phase { kWaiting, kRunning, kBackoff, kFinished };

  struct Child {
    const ProcessSpec* spec = nullptr;
    CommandLine command;
    std::string color;  // ANSI escape of the prefix, empty without colour
    Phase phase = Phase::kWaiting;
    pid_t pid = -1;
    Clock::time_point started_at, restart_at;
    int restarts = 0;     // over the launcher's life
    int consecutive = 0;  // restarts since the last long enough run (back-off exponent)
    bool ever_started = false;
    bool ready = false;  // printed "ready <id>" in its current run
    std::optional<int> status;
    const char* label() const { return command.instance->label.c_str(); }
  };

  struct Pipe {
    int fd = -1;
    Child* child = nullptr;
    bool is_err = false;
    std::string partial;
  };

  // One participant per DDS place that a live_components gate watches.
  struct Watcher {
    std::shared_ptr<transport::Participant> participant;
    transport::Reader<transport::Statistics> reader;
    std::map<std::string, std::pair<double, Clock::time_point>> live;  // source -> value, when
  };

  const GraphFile& graph;
  LaunchOptions options;
  std::shared_ptr<spdlog::logger> log = fdp::log::get("launch");
  std::vector<std::unique_ptr<Child>> children;
  std::vector<std::unique_ptr<Pipe>> pipes;
  std::map<DdsPlace, std::unique_ptr<Watcher>> watchers;
  int signal_fd = -1;
  int max_fd = 1024;
  Clock::time_point launched_at;
  bool announced = false;
  bool stopping = false;
  bool killed = false;
  Clock::time_point kill_at;
  int exit_code = 0;

  State(const GraphFile& g, LaunchOptions o) : graph(g), options(std::move(o)) {}

  ~State() {
    for (auto& p : pipes) {
      if (p->fd >= 0) close(p->fd);
    }
    if (signal_fd >= 0) close(signal_fd);
  }

  // --- output ------------------------------------------------------------------------------

  void emit(Pipe& p, const std::string& line) {
    FILE* f = p.is_err ? options.err : options.out;
    if (p.child->color.empty()) {
      std::fprintf(f, "[%s] %s\n", p.child->label(), line.c_str());
    } else {
      std::fprintf(f, "%s[%s]\033[0m %s\n", p.child->color.c_str(), p.child->label(), line.c_str());
    }
    if (!p.is_err && line.rfind("ready ", 0) == 0 && p.child->phase == Phase::kRunning &&
        !p.child->ready) {
      p.child->ready = true;
      log->info("{} is ready ({})", p.child->label(), line.substr(6));
    }
  }

  // Reads what is there; false at end of file (the pipe is then closed).
  bool read_pipe(Pipe& p) {
    char buf[65536];
    while (true) {
      const ssize_t n = read(p.fd, buf, sizeof buf);
      if (n > 0) {
        p.partial.append(buf, static_cast<size_t>(n));
        size_t start = 0, nl;
        while ((nl = p.partial.find('\n', start)) != std::string::npos) {
          emit(p, p.partial.substr(start, nl - start));
          start = nl + 1;
        }
        p.partial.erase(0, start);
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
      if (!p.partial.empty()) emit(p, p.partial);  // a last line without '\n'
      p.partial.clear();
      close(p.fd);
      p.fd = -1;
      break;
    }
    std::fflush(p.is_err ? options.err : options.out);
    return p.fd >= 0;
  }

  void status_line(const std::string& line) {
    std::fprintf(options.out, "%s\n", line.c_str());
    std::fflush(options.out);
  }

  // --- processes ---------------------------------------------------------------------------

  void spawn(Child& c) {
    int out[2], err[2];
    if (pipe2(out, O_CLOEXEC) != 0 || pipe2(err, O_CLOEXEC) != 0)
      fail("{}: pipe failed: {}", c.label(), std::strerror(errno));
    // Everything the child needs is built before fork: after it only async-signal-safe calls.
    std::vector<std::string> env_strings;
    std::map<std::string, size_t> env_index;
    for (char** e = environ; e && *e; ++e) {
      std::string kv(*e);
      env_index[kv.substr(0, kv.find('='))] = env_strings.size();
      env_strings.push_back(kv);
    }
    for (const auto& [k, v] : c.command.env) {
      auto it = env_index.find(k);
      if (it != env_index.end()) {
        env_strings[it->second] = k + "=" + v;
      } else {
        env_index[k] = env_strings.size();
        env_strings.push_back(k + "=" + v);
      }
    }
    std::vector<char*> envp, argv;
    for (auto& s : env_strings) envp.push_back(s.data());
    envp.push_back(nullptr);
    std::vector<std::string> args = {c.command.path};
    args.insert(args.end(), c.command.instance->args.begin(), c.command.instance->args.end());
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    const pid_t parent = getpid();
    const int fd_limit = max_fd;

    const pid_t pid = fork();
    if (pid < 0) fail("{}: fork failed: {}", c.label(), std::strerror(errno));
    if (pid == 0) {
      // Own process group, so that a signal to the group reaches what the child starts too.
      setpgid(0, 0);
      // Killed with the launcher even if the launcher is SIGKILLed.
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (getppid() != parent) _exit(1);
      sigset_t none;
      sigemptyset(&none);
      sigprocmask(SIG_SETMASK, &none, nullptr);
      struct sigaction dfl;
      std::memset(&dfl, 0, sizeof dfl);
      dfl.sa_handler = SIG_DFL;
      for (int sig : {SIGPIPE, SIGINT, SIGTERM, SIGCHLD, SIGHUP}) sigaction(sig, &dfl, nullptr);
      const int null = open("/dev/null", O_RDONLY);
      if (null >= 0) dup2(null, 0);
      dup2(out[1], 1);
      dup2(err[1], 2);
      for (int fd = 3; fd < fd_limit; ++fd) close(fd);  // the launcher's DDS sockets too
      execve(argv[0], argv.data(), envp.data());
      const char msg[] = "fdp_launch: exec failed\n";
      [[maybe_unused]] ssize_t w = write(2, msg, sizeof msg - 1);
      _exit(127);
    }
    setpgid(pid, pid);  // also here: no window where a signal to the group misses it
    close(out[1]);
    close(err[1]);
    for (int fd : {out[0], err[0]}) {
      fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
      auto p = std::make_unique<Pipe>();
      p->fd = fd;
      p->child = &c;
      p->is_err = fd == err[0];
      pipes.push_back(std::move(p));
    }
    c.pid = pid;
    c.phase = Phase::kRunning;
    c.started_at = Clock::now();
    c.ever_started = true;
    c.ready = false;
    status_line(fmt::format("started {} pid {}", c.label(), pid));
    log->debug("{}: {}", c.label(), c.command.text());
  }

  void reap() {
    while (true) {
      int status = 0;
      const pid_t pid = waitpid(-1, &status, WNOHANG);
      if (pid <= 0) return;
      auto it = std::find_if(children.begin(), children.end(),
                             [&](const auto& c) { return c->pid == pid; });
      if (it == children.end()) continue;
      on_exit(**it, status);
    }
  }

  void on_exit(Child& c, int status) {
    const auto now = Clock::now();
    // Whatever the process left in its group goes with it (it could hold our pipes open).
    kill(-c.pid, SIGKILL);
    status_line(fmt::format("exited {} pid {} {}", c.label(), c.pid, describe(status)));
    c.pid = -1;
    c.ready = false;
    c.status = status;
    const bool ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
    const Restart& r = c.spec->restart;
    const bool wants =
        r.policy == RestartPolicy::kAlways || (r.policy == RestartPolicy::kOnFailure && !ok);
    if (stopping) {
      c.phase = Phase::kFinished;
      log->info("{} stopped ({})", c.label(), describe(status));
      return;
    }
    if (!wants) {
      c.phase = Phase::kFinished;
      if (ok) {
        log->info("{} finished ({})", c.label(), describe(status));
      } else {
        log->warn("{} exited with {}; not restarted (restart policy {}); the others keep running",
                  c.label(), describe(status), to_string(r.policy));
      }
      return;
    }
    if (r.max_restarts && c.restarts >= *r.max_restarts) {
      c.phase = Phase::kFinished;
      log->error("{} exited with {}; gave up after {} restart(s) (max_restarts {})", c.label(),
                 describe(status), c.restarts, *r.max_restarts);
      return;
    }
    if (now - c.started_at >= r.reset_after) c.consecutive = 0;
    ++c.consecutive;
    ++c.restarts;
    const milliseconds delay = r.backoff(c.consecutive);
    c.phase = Phase::kBackoff;
    c.restart_at = now + delay;
    log->warn("{} exited with {} after {:.1f} s; restart {} in {:.2f} s (policy {})", c.label(),
              describe(status), secs(now - c.started_at), c.restarts,
              static_cast<double>(delay.count()) / 1000.0, to_string(r.policy));
  }

  // --- gates -------------------------------------------------------------------------------

  std::vector<Child*> local_instances(const std::string& process) {
    std::vector<Child*> out;
    for (auto& c : children) {
      if (c->spec->name == process) out.push_back(c.get());
    }
    return out;
  }

  void open_watchers() {
    for (auto& c : children) {
      if (c->spec->gate.live_components <= 0) continue;
      const DdsPlace& place = c->command.instance->dds;
      if (watchers.count(place)) continue;
      transport::ParticipantOptions o;
      o.name = "launch";
      o.topic_prefix = place.topic_prefix;
      o.partition = place.partition;
      o.profile = place.profile == "multi-interface" ? transport::Profile::kMultiInterface
                                                     : transport::Profile::kLoopback;
      o.interfaces = place.interfaces;
      o.peers = place.peers;
      o.security_dir = place.secure;
      o.security_role = "launcher";
      auto w = std::make_unique<Watcher>();
      w->participant =
          transport::make_participant(transport::parse_vendor(place.vendor), place.domain, o);
      w->reader = w->participant->create_reader<transport::Statistics>();
      log->info("watching statistics on {} domain {} prefix '{}'", place.vendor, place.domain,
                place.topic_prefix);
      watchers[place] = std::move(w);
    }
  }

  void poll_statistics() {
    const auto now = Clock::now();
    for (auto& [place, w] : watchers) {
      for (auto& s : w->reader.take_all()) {
        if (!transport::statistics_problem(s.data).empty()) continue;
        for (size_t i = 0; i < s.data.names.size(); ++i) {
          if (s.data.names[i] != "live_components") continue;
          if (!w->live.count(s.data.source_id))
            bounded::make_room(w->live, transport::kMaxPeers,
                               [](const auto& v) { return v.second; });
          w->live[s.data.source_id] = {s.data.values[i], now};
        }
      }
    }
  }

  int live_components(const Child& c) {
    auto it = watchers.find(c.command.instance->dds);
    if (it == watchers.end()) return 0;
    double best = 0;
    const auto now = Clock::now();
    for (const auto& [source, v] : it->second->live) {
      if (source.rfind(c.spec->gate.router_source, 0) == 0 && now - v.second < kStatisticsFresh)
        best = std::max(best, v.first);
    }
    return static_cast<int>(best);
  }

  bool gate_holds(Child& c) {
    const Gate& g = c.spec->gate;
    for (const auto& name : g.ready) {
      for (Child* d : local_instances(name)) {
        if (!d->ready) return false;
      }
    }
    for (const auto& name : g.exited) {
      for (Child* d : local_instances(name)) {
        if (d->phase != Phase::kFinished || !d->status || *d->status != 0) return false;
      }
    }
    if (g.live_components > 0 && live_components(c) < g.live_components) return false;
    return true;
  }

  // --- the loop ----------------------------------------------------------------------------

  void begin_stop(int code, const std::string& why) {
    if (stopping) return;
    stopping = true;
    exit_code = code;
    kill_at = Clock::now() + options.grace;
    log->info("stopping ({}): SIGTERM to every process, SIGKILL after {:.1f} s", why,
              static_cast<double>(options.grace.count()) / 1000.0);
    for (auto& c : children) {
      if (c->phase == Phase::kRunning) {
        kill(-c->pid, SIGTERM);
      } else {
        c->phase = Phase::kFinished;  // waiting or backing off: never started again
      }
    }
  }

  void kill_all() {
    for (auto& c : children) {
      if (c->phase == Phase::kRunning) {
        log->warn("{} pid {} still running after the grace period: SIGKILL", c->label(), c->pid);
        kill(-c->pid, SIGKILL);
      }
    }
    killed = true;
  }

  void on_signal() {
    signalfd_siginfo info;
    while (read(signal_fd, &info, sizeof info) == static_cast<ssize_t>(sizeof info)) {
      const int sig = static_cast<int>(info.ssi_signo);
      if (sig == SIGCHLD) continue;  // reaped below in any case
      if (stopping && !killed) {
        log->warn("signal {} again: SIGKILL now", sig);
        kill_all();
      } else {
        begin_stop(0, fmt::format("signal {}", sig));
      }
    }
    reap();
  }

  // What is left to do: false when nothing runs and nothing can start any more.
  bool step(Clock::time_point now) {
    if (stopping) {
      if (!killed && now >= kill_at) kill_all();
      return std::any_of(children.begin(), children.end(),
                         [](const auto& c) { return c->phase == Phase::kRunning; });
    }
    poll_statistics();
    for (auto& c : children) {
      if (c->phase == Phase::kWaiting) {
        if (gate_holds(*c)) {
          log->info("{}: start_after holds", c->label());
          spawn(*c);
        } else if (c->spec->gate.timeout.count() > 0 &&
                   now - launched_at >= c->spec->gate.timeout) {
          log->error("{}: start_after did not hold within {:.1f} s", c->label(),
                     static_cast<double>(c->spec->gate.timeout.count()) / 1000.0);
          begin_stop(1, "a gate timed out");
          return true;
        }
      } else if (c->phase == Phase::kBackoff && now >= c->restart_at) {
        spawn(*c);
      }
    }
    if (!announced && std::all_of(children.begin(), children.end(),
                                  [](const auto& c) { return c->ever_started; })) {
      announced = true;
      status_line(fmt::format("launched {} processes", children.size()));
    }
    if (const std::string& name = graph.exit_with(); !name.empty()) {
      auto mine = local_instances(name);
      if (!mine.empty() && std::all_of(mine.begin(), mine.end(),
                                       [](Child* c) { return c->phase == Phase::kFinished; })) {
        int code = 0;
        for (Child* c : mine) {
          if (c->status && exit_code_of(*c->status) != 0 && code == 0)
            code = exit_code_of(*c->status);
        }
        begin_stop(code, fmt::format("exit_with {} finished with {}", name, code));
        return true;
      }
    }
    // Something can still happen: a process runs or will restart, or waits on DDS statistics
    // (which processes of other hosts can satisfy).
    const bool alive = std::any_of(children.begin(), children.end(), [](const auto& c) {
      return c->phase == Phase::kRunning || c->phase == Phase::kBackoff ||
             (c->phase == Phase::kWaiting && c->spec->gate.live_components > 0);
    });
    if (!alive) {
      bool all_ok = true;
      for (auto& c : children) {
        if (c->phase == Phase::kWaiting) {
          log->error("{} never started: what it waits for has finished", c->label());
          all_ok = false;
        } else if (!c->status || *c->status != 0) {
          all_ok = false;
        }
      }
      exit_code = all_ok ? 0 : 1;
      log->info("nothing left to run; exiting with {}", exit_code);
    }
    return alive;
  }

  milliseconds poll_timeout(Clock::time_point now) {
    Clock::time_point next = now + std::chrono::seconds(1);
    for (auto& c : children) {
      if (c->phase == Phase::kBackoff) next = std::min(next, c->restart_at);
      if (c->phase == Phase::kWaiting) next = std::min(next, now + kGatePoll);
    }
    if (stopping && !killed) next = std::min(next, kill_at);
    return std::max(milliseconds(0),
                    std::chrono::duration_cast<milliseconds>(next - now) + milliseconds(1));
  }

  void poll_once(milliseconds timeout) {
    std::vector<pollfd> fds = {{signal_fd, POLLIN, 0}};
    std::vector<Pipe*> owners = {nullptr};
    for (auto& p : pipes) {
      if (p->fd < 0) continue;
      fds.push_back({p->fd, POLLIN, 0});
      owners.push_back(p.get());
    }
    const int r = poll(fds.data(), fds.size(), static_cast<int>(timeout.count()));
    if (r < 0 && errno != EINTR) fail("poll failed: {}", std::strerror(errno));
    if (r <= 0) return;
    // Output before exits, so that a child's last lines come before its "exited" line.
    for (size_t i = 1; i < fds.size(); ++i) {
      if (fds[i].revents) read_pipe(*owners[i]);
    }
    if (fds[0].revents) on_signal();
    pipes.erase(std::remove_if(pipes.begin(), pipes.end(), [](const auto& p) { return p->fd < 0; }),
                pipes.end());
  }

  int run() {
    sigset_t set;
    sigemptyset(&set);
    for (int sig : {SIGINT, SIGTERM, SIGCHLD}) sigaddset(&set, sig);
    pthread_sigmask(SIG_BLOCK, &set, nullptr);
    signal_fd = signalfd(-1, &set, SFD_NONBLOCK | SFD_CLOEXEC);
    if (signal_fd < 0) fail("signalfd failed: {}", std::strerror(errno));
    signal(SIGPIPE, SIG_IGN);  // a reader of our stdout went away: keep supervising
    // What the children leave behind (orphaned grandchildren) is reparented to us and reaped,
    // rather than to a PID 1 that may never reap it.
    prctl(PR_SET_CHILD_SUBREAPER, 1);
    rlimit rl;
    if (getrlimit(RLIMIT_NOFILE, &rl) == 0 && rl.rlim_cur != RLIM_INFINITY)
      max_fd = static_cast<int>(std::min<rlim_t>(rl.rlim_cur, 65536));

    static const char* kColors[] = {"\033[1;32m", "\033[1;34m", "\033[1;35m",
                                    "\033[1;36m", "\033[1;33m", "\033[1;31m"};
    std::map<std::string, size_t> color_of;  // one colour per process, in graph order
    for (const auto& cmd : plan(graph, options, /*strict=*/true)) {
      auto c = std::make_unique<Child>();
      c->spec = graph.find(cmd.instance->name);
      c->command = cmd;
      const size_t k = color_of.emplace(cmd.instance->name, color_of.size()).first->second;
      if (options.color) c->color = kColors[k % 6];
      children.push_back(std::move(c));
    }
    if (children.empty()) {
      log->warn("no process of {} runs on host '{}'", graph.origin(), options.host);
      return 0;
    }
    open_watchers();
    launched_at = Clock::now();
    for (auto& c : children) {
      if (c->spec->gate.empty()) spawn(*c);
    }
    while (true) {
      const auto now = Clock::now();
      if (!step(now)) break;
      poll_once(poll_timeout(Clock::now()));
    }
    // The children's last output (their groups are gone, so the pipes end soon).
    const auto until = Clock::now() + kDrainOutput;
    while (!pipes.empty() && Clock::now() < until) poll_once(milliseconds(50));
    return exit_code;
  }
};

Supervisor::Supervisor(const GraphFile& graph, LaunchOptions options)
    : s_(std::make_unique<State>(graph, std::move(options))) {}

Supervisor::~Supervisor() = default;

int Supervisor::run() { return s_->run(); }

}  // namespace fdp::launch
