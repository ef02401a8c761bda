#include "common/isolated.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <exception>

#include <fmt/format.h>

#include "common/process_info.h"

// A sanitizer's hook, present only in a sanitized build (weak: null otherwise).
extern "C" void __sanitizer_set_death_callback(void (*)(void)) __attribute__((weak));

namespace fdp::isolated {
namespace {

constexpr int kExitError = 3;   // work threw; its message is on the pipe
constexpr int kExitOrphan = 4;  // the parent was gone before the work began

void write_all(int fd, const char* p, size_t n) {
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return;
    p += w;
    n -= static_cast<size_t>(w);
  }
}

[[noreturn]] void child(int fd, pid_t parent, const std::function<void()>& work) {
  // The child dies with the parent: only the parent watches its time and memory, so an orphan
  // left by a parent killed outright (kill -9, the OOM killer) would loop in libhdf5 unbounded.
  // The check after the prctl covers a parent that died before it.
  if (::prctl(PR_SET_PDEATHSIG, SIGKILL) != 0 || ::getppid() != parent) ::_exit(kExitOrphan);
  // The child dies of its own crash, not through the handlers it inherited: a fuzzer's would
  // record the parent's input as a crash (it did, for every input libhdf5 crashed on), a
  // program's would run its shutdown.
  for (int sig : {SIGSEGV, SIGBUS, SIGILL, SIGFPE, SIGABRT}) ::signal(sig, SIG_DFL);
  if (__sanitizer_set_death_callback) __sanitizer_set_death_callback(nullptr);
  ::signal(SIGPIPE, SIG_IGN);
  int code = 0;
  try {
    work();
  } catch (const std::exception& e) {
    const std::string what = e.what();
    write_all(fd, what.data(), std::min(what.size(), kMaxMessageBytes));
    code = kExitError;
  } catch (...) {
    const char what[] = "an exception that is not a std::exception";
    write_all(fd, what, sizeof what - 1);
    code = kExitError;
  }
  ::_exit(code);
}

std::string describe(int status) {
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    return fmt::format("killed by signal {} ({})", sig, ::strsignal(sig));
  }
  return fmt::format("exited with status {}", WEXITSTATUS(status));
}

}  // namespace

// Out of a fuzzer's coverage (clang's): how often the watch loop turns counts time, not the
// input, and counted as coverage it lets a fuzzer keep an input for being slow.
#if defined(__clang__)
#define FDP_NO_FUZZER_COVERAGE __attribute__((no_sanitize("coverage")))
#else
#define FDP_NO_FUZZER_COVERAGE
#endif

FDP_NO_FUZZER_COVERAGE Outcome run(const std::function<void()>& work,
                                   std::chrono::milliseconds timeout,
                                   int64_t max_added_resident_bytes) {
  Outcome out;
  // The child starts with this process's pages (shared until written): its limit is relative.
  const int64_t rss_limit =
      max_added_resident_bytes > 0 ? process::current_rss_bytes() + max_added_resident_bytes : 0;
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    out.kind = Outcome::Kind::kNotStarted;
    out.message = fmt::format("pipe: {}", std::strerror(errno));
    return out;
  }
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    out.kind = Outcome::Kind::kNotStarted;
    out.message = fmt::format("fork: {}", std::strerror(errno));
    ::close(fds[0]);
    ::close(fds[1]);
    return out;
  }
  if (pid == 0) {
    ::close(fds[0]);
    child(fds[1], parent, work);
  }
  ::close(fds[1]);
  // Read the child's message until it closes the pipe (it exits) or the time is up.
  const auto started = std::chrono::steady_clock::now();
  const auto deadline = started + timeout;
  bool timed_out = false;
  int64_t over_memory = 0;  // the resident set seen over the limit
  char buf[512];
  while (true) {
    const auto now = std::chrono::steady_clock::now();
    if (now >= deadline) {
      timed_out = true;
      break;
    }
    // Rounded up: cut to whole milliseconds, the last fraction of one waited for nothing and the
    // child was killed up to 1 ms before its time.
    const auto left = std::chrono::ceil<std::chrono::milliseconds>(deadline - now);
    pollfd p{fds[0], POLLIN, 0};
    const int64_t wait_ms =
        std::min<int64_t>(left.count(), rss_limit > 0 ? kMemoryPollMs : 1 << 30);
    const int r = ::poll(&p, 1, static_cast<int>(wait_ms));
    if (r < 0 && errno == EINTR) continue;
    if (r == 0) {  // the loop re-checks the deadline; and the child's memory
      if (rss_limit > 0) {
        const int64_t rss = process::current_rss_bytes(pid);
        if (rss > rss_limit) {
          over_memory = rss;
          break;
        }
      }
      continue;
    }
    const ssize_t n = ::read(fds[0], buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // EOF: the child is gone (or going)
    if (out.message.size() < kMaxMessageBytes) {
      out.message.append(buf,
                         std::min(static_cast<size_t>(n), kMaxMessageBytes - out.message.size()));
    }
  }
  ::close(fds[0]);
  out.ran_for = std::chrono::steady_clock::now() - started;
  if (timed_out || over_memory > 0) ::kill(pid, SIGKILL);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (timed_out) {
    out.kind = Outcome::Kind::kTimedOut;
    out.message = fmt::format("still running after {} ms; killed", timeout.count());
  } else if (over_memory > 0) {
    out.kind = Outcome::Kind::kOverMemory;
    out.message = fmt::format(
        "its resident set grew by {} MiB, more than the {} MiB allowed; killed",
        (over_memory - rss_limit + max_added_resident_bytes) >> 20, max_added_resident_bytes >> 20);
  } else if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
    out.kind = Outcome::Kind::kOk;
    out.message.clear();
  } else if (WIFEXITED(status) && WEXITSTATUS(status) == kExitError) {
    out.kind = Outcome::Kind::kError;
  } else {
    out.kind = Outcome::Kind::kCrashed;
    out.message = describe(status);
  }
  return out;
}

}  // namespace fdp::isolated
