#include "common/signals.h"

#include <pthread.h>
#include <signal.h>

#include <cerrno>

namespace fdp::signals {
namespace {

sigset_t termination_set() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  return set;
}

}  // namespace

void block_termination_signals() {
  const sigset_t set = termination_set();
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
}

std::optional<int> wait_for_termination(std::chrono::milliseconds timeout) {
  const sigset_t set = termination_set();
  timespec ts;
  ts.tv_sec = timeout.count() / 1000;
  ts.tv_nsec = (timeout.count() % 1000) * 1000000;
  while (true) {
    const int sig = sigtimedwait(&set, nullptr, &ts);
    if (sig > 0) return sig;
    if (errno == EINTR) continue;  // another signal; the remaining time is close enough
    return std::nullopt;           // EAGAIN: timeout
  }
}

}  // namespace fdp::signals
