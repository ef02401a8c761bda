#pragma once
// A hang leaves evidence. ctest kills a test that outlives its TIMEOUT with SIGKILL and prints
// nothing but "Timeout", so a rare hang (a DDS library's teardown, a wait that never ends) shows
// up as a red run with no clue. fdp_test sets FDP_TEST_WATCHDOG_S a little under the ctest
// timeout; when a test process is still running then, the watchdog prints the running test's
// name, every thread's stack and the process's children to stderr, kills the children and
// aborts, so the test fails with its stacks in ctest's output instead of being killed silently.
#include <sys/types.h>

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

namespace fdp::testing {

class Watchdog {
 public:
  // Reads FDP_TEST_WATCHDOG_S (seconds, > 0); unset or empty: no watchdog. A value that is not a
  // positive number ends the process with a message naming it (a typo must not disable it).
  static Watchdog from_environment();

  explicit Watchdog(std::chrono::milliseconds after);  // zero: none
  ~Watchdog();  // the tests finished in time: stops the watch
  Watchdog(const Watchdog&) = delete;
  Watchdog& operator=(const Watchdog&) = delete;
  Watchdog(Watchdog&&) = delete;

 private:
  void watch(std::chrono::milliseconds after);

  std::mutex mutex_;
  std::condition_variable cv_;
  bool done_ = false;
  std::thread thread_;
};

// Writes the stack of every other thread of this process to stderr, demangled (each records its
// frames in a signal handler, the caller prints them; a thread that blocks signals is named with
// its kernel wait channel instead), then this process's children with their command lines and
// states, and returns the children's pids. It allocates: a thread hung inside malloc could hang
// it too.
std::vector<pid_t> print_all_stacks();

}  // namespace fdp::testing
