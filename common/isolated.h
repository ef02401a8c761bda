#pragma once
// Work run in a throw-away child process (fork), so that a crash or hang inside a library fdp
// cannot fix (libhdf5 on a hostile file: a heap overflow in its object-header decoder, found by
// fuzzing) costs the child and not this process. The child runs only `work` and leaves with
// _exit: no atexit handlers, no stdio flush, nothing of the parent's open files written.
// Caveat: a fork copies one thread; `work` must not need a lock another thread of this process
// may hold at the time (fdp opens datasets before other threads read from them).
#include <chrono>
#include <functional>
#include <string>

namespace fdp::isolated {

struct Outcome {
  enum class Kind {
    kOk,          // work returned
    kError,       // work threw; `message` is its what() (at most kMaxMessageBytes)
    kCrashed,     // the child died: `message` says by which signal or exit code
    kTimedOut,    // still running after the timeout; it was killed
    kNotStarted,  // fork or pipe failed; `message` says why
  };
  Kind kind = Kind::kOk;
  std::string message;
};

inline constexpr size_t kMaxMessageBytes = 4096;

Outcome run(const std::function<void()>& work, std::chrono::milliseconds timeout);

}  // namespace fdp::isolated
