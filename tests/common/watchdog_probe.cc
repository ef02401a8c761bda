// A test binary for watchdog_test.cc, not registered with ctest: probe.hangs blocks its main
// thread, a worker thread and a thread that blocks every signal, with a child process running,
// until the watchdog (tests/support/test_main.cc, FDP_TEST_WATCHDOG_S) fires; each waits at most
// 20 s, so a watchdog that never fires fails the probe instead of hanging it. probe.passes ends
// at once.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <pthread.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <thread>

extern char** environ;

// extern "C" and exported (ENABLE_EXPORTS): the names the stacks must show.
extern "C" __attribute__((noinline)) void fdp_probe_main_waits() {
  std::this_thread::sleep_for(std::chrono::seconds(20));
}
extern "C" __attribute__((noinline)) void fdp_probe_worker_waits() {
  std::this_thread::sleep_for(std::chrono::seconds(20));
}

TEST(probe, hangs) {
  pid_t child = -1;
  char sleep_path[] = "sleep", seconds[] = "20";
  char* argv[] = {sleep_path, seconds, nullptr};
  // Its output to /dev/null: it must not hold the reader's pipe open past the probe's end.
  posix_spawn_file_actions_t quiet;
  ::posix_spawn_file_actions_init(&quiet);
  ::posix_spawn_file_actions_addopen(&quiet, 1, "/dev/null", O_WRONLY, 0);
  ::posix_spawn_file_actions_adddup2(&quiet, 1, 2);
  ASSERT_EQ(::posix_spawnp(&child, "sleep", &quiet, nullptr, argv, environ), 0);
  ::posix_spawn_file_actions_destroy(&quiet);
  std::thread worker([] {
    ::pthread_setname_np(::pthread_self(), "probe-worker");
    fdp_probe_worker_waits();
  });
  std::thread masked([] {
    ::pthread_setname_np(::pthread_self(), "probe-masked");
    sigset_t all;
    sigfillset(&all);
    ::pthread_sigmask(SIG_BLOCK, &all, nullptr);
    std::this_thread::sleep_for(std::chrono::seconds(20));
  });
  fdp_probe_main_waits();
  worker.join();
  masked.join();
  ::kill(child, SIGKILL);
  ::waitpid(child, nullptr, 0);
  ADD_FAILURE() << "the watchdog did not fire within 20 s";
}

TEST(probe, passes) { SUCCEED(); }
