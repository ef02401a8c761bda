#include "tests/support/watchdog.h"

#include <dirent.h>
#include <execinfo.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <cxxabi.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "common/process_info.h"

namespace fdp::testing {
namespace {

// The thread asked for its stack records it here; only the thread asked does, so a signal that
// arrives late cannot overwrite the next thread's frames.
std::atomic<pid_t> g_asked{0};
std::atomic<pid_t> g_answered{0};
void* g_frames[64];
int g_count = 0;

int dump_signal() { return SIGRTMIN + 4; }

void on_dump_signal(int) {
  const int saved = errno;
  const pid_t self = ::gettid();
  if (g_asked.load() == self) {
    g_count = ::backtrace(g_frames, 64);
    g_answered.store(self);
  }
  errno = saved;
}

// "binary(_ZN3fdp1fEv+0x1c)[0x...]" with the C++ name demangled: "binary(fdp::f()+0x1c)[0x...]".
std::string demangled(const char* frame) {
  std::string line(frame);
  const auto open = line.find('('), plus = line.find('+', open == std::string::npos ? 0 : open);
  if (open == std::string::npos || plus == std::string::npos || plus == open + 1) return line;
  int status = -1;
  char* name = abi::__cxa_demangle(line.substr(open + 1, plus - open - 1).c_str(), nullptr, nullptr,
                                   &status);
  if (status == 0 && name != nullptr) line = line.substr(0, open + 1) + name + line.substr(plus);
  std::free(name);
  return line;
}

void print_frames() {
  char** symbols = ::backtrace_symbols(g_frames, g_count);
  // The first two frames are the handler and the signal trampoline.
  for (int i = 2; i < g_count; ++i)
    std::fprintf(stderr, "  %s\n", symbols ? demangled(symbols[i]).c_str() : "?");
  std::free(symbols);
}

std::string read_line(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  return line;
}

std::vector<pid_t> numeric_entries(const char* dir) {
  std::vector<pid_t> out;
  if (DIR* d = ::opendir(dir)) {
    while (const dirent* e = ::readdir(d)) {
      char* end = nullptr;
      const long v = std::strtol(e->d_name, &end, 10);
      if (end != e->d_name && *end == '\0' && v > 0) out.push_back(static_cast<pid_t>(v));
    }
    ::closedir(d);
  }
  return out;
}

std::vector<pid_t> print_children() {
  std::vector<pid_t> children;
  const pid_t self = ::getpid();
  for (pid_t pid : numeric_entries("/proc")) {
    const auto st = process::state_of(pid);
    if (st.parent != self) continue;
    std::ifstream in("/proc/" + std::to_string(pid) + "/cmdline");
    std::string cmdline((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    for (char& c : cmdline)
      if (c == '\0') c = ' ';
    std::fprintf(stderr, "watchdog: child %d, state %c, wait channel %s: %s\n", pid, st.state,
                 read_line("/proc/" + std::to_string(pid) + "/wchan").c_str(), cmdline.c_str());
    children.push_back(pid);
  }
  return children;
}

}  // namespace

std::vector<pid_t> print_all_stacks() {
  struct sigaction sa {};
  sa.sa_handler = on_dump_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  ::sigaction(dump_signal(), &sa, nullptr);
  const pid_t pid = ::getpid(), me = ::gettid();
  const auto threads = numeric_entries("/proc/self/task");
  std::fprintf(stderr, "watchdog: %zu threads in process %d\n", threads.size(), pid);
  for (pid_t tid : threads) {
    const std::string task = "/proc/self/task/" + std::to_string(tid);
    const std::string name = read_line(task + "/comm");
    if (tid == me) {
      std::fprintf(stderr, "watchdog: thread %d (%s): the watchdog itself\n", tid, name.c_str());
      continue;
    }
    std::fprintf(stderr, "watchdog: thread %d (%s):\n", tid, name.c_str());
    std::fflush(stderr);
    g_asked.store(tid);
    bool answered = false;
    if (::tgkill(pid, tid, dump_signal()) == 0) {
      for (int i = 0; i < 100 && !answered; ++i) {
        answered = g_answered.load() == tid;
        if (!answered) ::usleep(10000);
      }
    }
    if (answered) print_frames();
    if (!answered)
      std::fprintf(stderr, "  (no stack: the thread blocks signals or is gone; wait channel %s)\n",
                   read_line(task + "/wchan").c_str());
  }
  g_asked.store(0);
  auto children = print_children();
  std::fflush(stderr);
  return children;
}

Watchdog Watchdog::from_environment() {
  const char* v = std::getenv("FDP_TEST_WATCHDOG_S");
  if (v == nullptr || *v == '\0') return Watchdog(std::chrono::milliseconds(0));
  char* end = nullptr;
  const double s = std::strtod(v, &end);
  if (end == v || *end != '\0' || !(s > 0) || s > 1e6) {
    std::fprintf(stderr, "test_main: FDP_TEST_WATCHDOG_S=\"%s\" is not a number of seconds > 0\n",
                 v);
    std::exit(2);
  }
  return Watchdog(std::chrono::milliseconds(static_cast<long long>(s * 1000)));
}

Watchdog::Watchdog(std::chrono::milliseconds after) {
  if (after.count() <= 0) return;
  // backtrace() loads libgcc's unwinder on its first call, which allocates: not in a handler.
  void* warm[4];
  ::backtrace(warm, 4);
  thread_ = std::thread([this, after] { watch(after); });
}

Watchdog::~Watchdog() {
  if (!thread_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    done_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void Watchdog::watch(std::chrono::milliseconds after) {
  {
    std::unique_lock<std::mutex> lock(mutex_);
    if (cv_.wait_for(lock, after, [this] { return done_; })) return;
  }
  const auto* test = ::testing::UnitTest::GetInstance()->current_test_info();
  std::fprintf(stderr,
               "\nwatchdog: test %s%s%s still running after %.1f s (FDP_TEST_WATCHDOG_S); the "
               "stacks of its threads follow, then it aborts\n",
               test ? test->test_suite_name() : "(none)", test ? "." : "", test ? test->name() : "",
               after.count() / 1000.0);
  // Its children (a graph's router and actors) would outlive it on its DDS domain, as they do
  // ctest's kill, and load the tests after it.
  const auto children = print_all_stacks();
  for (pid_t pid : children) ::kill(pid, SIGKILL);
  std::fprintf(stderr, "watchdog: killed %zu child process(es); aborting\n", children.size());
  std::fflush(stderr);
  std::abort();
}

}  // namespace fdp::testing
