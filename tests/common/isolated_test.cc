// isolated::run: work in a forked child; what it returns, throws, dies of or hangs in comes
// back as an outcome, and this process is untouched.
#include "common/isolated.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>

namespace fdp {
namespace {
using namespace std::chrono_literals;
using Kind = isolated::Outcome::Kind;

TEST(isolated, work_that_returns_is_ok_and_runs_in_another_process) {
  int touched = 0;
  const pid_t parent = ::getpid();
  const auto o = isolated::run(
      [&] {
        touched = 1;  // the child's copy
        if (::getpid() == parent) throw std::runtime_error("ran in the parent");
      },
      10s);
  EXPECT_EQ(o.kind, Kind::kOk) << o.message;
  EXPECT_EQ(o.message, "");
  EXPECT_EQ(touched, 0);
}

TEST(isolated, an_exception_comes_back_with_its_message_bounded) {
  auto o = isolated::run([] { throw std::runtime_error("dataset x.hdf5: no group 'data'"); }, 10s);
  EXPECT_EQ(o.kind, Kind::kError);
  EXPECT_EQ(o.message, "dataset x.hdf5: no group 'data'");
  o = isolated::run([] { throw std::runtime_error(std::string(100000, 'e')); }, 10s);
  EXPECT_EQ(o.kind, Kind::kError);
  EXPECT_EQ(o.message, std::string(isolated::kMaxMessageBytes, 'e'));
  o = isolated::run([] { throw 7; }, 10s);
  EXPECT_EQ(o.kind, Kind::kError);
  EXPECT_NE(o.message.find("not a std::exception"), std::string::npos) << o.message;
}

TEST(isolated, a_child_that_dies_is_named_by_its_signal_or_status) {
  auto o = isolated::run([] { ::kill(::getpid(), SIGKILL); }, 10s);
  EXPECT_EQ(o.kind, Kind::kCrashed);
  EXPECT_NE(o.message.find("signal 9"), std::string::npos) << o.message;
  // A segfault (under ASan its handler reports it and the child exits or aborts instead).
  o = isolated::run([] { ::raise(SIGSEGV); }, 10s);
  EXPECT_EQ(o.kind, Kind::kCrashed) << o.message;
  o = isolated::run([] { std::abort(); }, 10s);
  EXPECT_EQ(o.kind, Kind::kCrashed);
  EXPECT_NE(o.message.find("signal 6"), std::string::npos) << o.message;
  // What a sanitizer does without abort_on_error: a report, then exit(1).
  o = isolated::run([] { ::_exit(1); }, 10s);
  EXPECT_EQ(o.kind, Kind::kCrashed);
  EXPECT_EQ(o.message, "exited with status 1");
}

TEST(isolated, a_child_that_hangs_is_killed_at_the_timeout_and_reaped) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto o = isolated::run([] { std::this_thread::sleep_for(60s); }, 300ms);
  const auto took = std::chrono::steady_clock::now() - t0;
  EXPECT_EQ(o.kind, Kind::kTimedOut);
  EXPECT_NE(o.message.find("300 ms"), std::string::npos) << o.message;
  EXPECT_GE(took, 300ms);
  EXPECT_LT(took, 20s);
  // Reaped: no child of this process is left, not even a zombie.
  EXPECT_EQ(::waitpid(-1, nullptr, WNOHANG), -1);
  EXPECT_EQ(errno, ECHILD);
}

// Never before the timeout: the wait was once cut to whole milliseconds, so the last fraction
// of one counted as none and the child was killed up to 1 ms early (CI saw 299.8 ms of 300).
// Short timeouts make that fraction most of the wait, so the early kill shows every time; the
// child's time is what run() measured from the fork (the caller's clock also counts the fork
// and the reaping, which hid it).
TEST(isolated, a_child_is_never_killed_before_its_timeout) {
  for (const auto timeout : {1ms, 2ms, 3ms}) {
    for (int i = 0; i < 10; ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      const auto o = isolated::run([] { std::this_thread::sleep_for(60s); }, timeout);
      const auto took = std::chrono::steady_clock::now() - t0;
      ASSERT_EQ(o.kind, Kind::kTimedOut) << o.message;
      ASSERT_GE(o.ran_for, timeout) << "run " << i << ": killed after " << o.ran_for.count()
                                    << " ns of a " << timeout.count() << " ms timeout";
      ASSERT_GE(took, o.ran_for);
    }
  }
}

// Memory is counted from this process's resident set at the fork (the child shares it), and only
// what the child writes counts: an allocation it never touches is not the limit's business.
TEST(isolated, a_child_that_writes_more_memory_than_allowed_is_killed) {
  constexpr int64_t kMiB = 1 << 20;
  const auto write = [](int64_t bytes) {
    return [bytes] {
      std::unique_ptr<char[]> p(new char[bytes]);
      std::memset(p.get(), 1, bytes);
      std::this_thread::sleep_for(200ms);  // long enough to be seen at its largest
      if (p[bytes - 1] != 1) throw std::runtime_error("lost a write");
    };
  };
  const auto t0 = std::chrono::steady_clock::now();
  auto o = isolated::run(write(512 * kMiB), 30s, 64 * kMiB);
  EXPECT_EQ(o.kind, Kind::kOverMemory) << o.message;
  EXPECT_NE(o.message.find("more than the 64 MiB allowed"), std::string::npos) << o.message;
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 20s);
  o = isolated::run(write(16 * kMiB), 30s, 64 * kMiB);
  EXPECT_EQ(o.kind, Kind::kOk) << o.message;
  // 256 MiB reserved, one page written (under ASan its shadow adds 32 MiB at most).
  o = isolated::run(
      [] {
        std::unique_ptr<char[]> reserved(new char[256 * kMiB]);
        static_cast<volatile char*>(reserved.get())[0] = 1;
      },
      30s, 64 * kMiB);
  EXPECT_EQ(o.kind, Kind::kOk) << o.message;
  o = isolated::run(write(512 * kMiB), 30s);  // no limit
  EXPECT_EQ(o.kind, Kind::kOk) << o.message;
  EXPECT_EQ(::waitpid(-1, nullptr, WNOHANG), -1);
}

// A parent killed outright (kill -9) takes its child with it: only the parent watches the child's
// time and memory, and an orphan looping in libhdf5 would take memory until the OOM killer came.
// Here a helper (made the orphan's subreaper, so the orphan is its to reap) forks the parent,
// the parent runs a child that would sleep a minute, and the helper kills the parent.
TEST(isolated, a_child_dies_with_a_parent_killed_outright) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const pid_t helper = ::fork();
  ASSERT_GE(helper, 0);
  if (helper == 0) {
    if (::prctl(PR_SET_CHILD_SUBREAPER, 1) != 0) ::_exit(10);
    const pid_t parent = ::fork();
    if (parent < 0) ::_exit(11);
    if (parent == 0) {
      isolated::run(
          [&] {
            const pid_t me = ::getpid();
            if (::write(fds[1], &me, sizeof me) != sizeof me) ::_exit(1);
            std::this_thread::sleep_for(60s);
          },
          120s);
      ::_exit(0);
    }
    ::close(fds[1]);
    pid_t orphan = 0;
    if (::read(fds[0], &orphan, sizeof orphan) != sizeof orphan) ::_exit(12);
    ::kill(parent, SIGKILL);
    if (::waitpid(parent, nullptr, 0) != parent) ::_exit(13);
    // The orphan is reparented here; it must be dead within seconds, not the minute it sleeps.
    for (int i = 0; i < 500; ++i) {
      int status = 0;
      if (::waitpid(orphan, &status, WNOHANG) == orphan)
        ::_exit(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL ? 0 : 14);
      std::this_thread::sleep_for(10ms);
    }
    ::kill(orphan, SIGKILL);
    ::_exit(15);  // still alive 5 s after its parent died
  }
  ::close(fds[1]);
  int status = 0;
  ASSERT_EQ(::waitpid(helper, &status, 0), helper);
  ::close(fds[0]);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "10–13: the helper failed; 14: the child died otherwise; "
                                       "15: the child outlived its parent by 5 s";
}

}  // namespace
}  // namespace fdp
