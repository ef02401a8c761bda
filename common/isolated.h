#pragma once
// Work run in a throw-away child process (fork), so that a crash or hang inside a library fdp
// cannot fix (libhdf5 on a hostile file: a heap overflow in its object-header decoder, found by
// fuzzing) costs the child and not this process. The child runs only `work` and leaves with
// _exit: no atexit handlers, no stdio flush, nothing of the parent's open files written.
// The child is killed when the thread that called run() ends (the parent killed outright): an
// orphan would run unwatched.
// Caveat: a fork copies one thread; `work` must not need a lock another thread of this process
// may hold at the time (fdp opens datasets before other threads read from them).
#include <chrono>
#include <cstdint>
#include <functional>
#include <string>

namespace fdp::isolated {

struct Outcome {
  enum class Kind {
    kOk,          // work returned
    kError,       // work threw; `message` is its what() (at most kMaxMessageBytes)
    kCrashed,     // the child died: `message` says by which signal or exit code
    kTimedOut,    // still running after the timeout; it was killed
    kOverMemory,  // its resident set grew past the limit; it was killed
    kNotStarted,  // fork or pipe failed; `message` says why
  };
  Kind kind = Kind::kOk;
  std::string message;
  // From the fork until the child's end was seen, or until it was killed.
  std::chrono::nanoseconds ran_for{0};
};

inline constexpr size_t kMaxMessageBytes = 4096;

// max_added_resident_bytes > 0: the child is killed once its resident set exceeds this
// process's at the fork by more than that (a 20 KB file made libhdf5 write 3 GiB). It is
// watched from here every kMemoryPollMs, so it works under a sanitizer too (an address-space
// limit does not), and an allocation is seen once it is written, not when it is made.
inline constexpr int kMemoryPollMs = 10;
Outcome run(const std::function<void()>& work, std::chrono::milliseconds timeout,
            int64_t max_added_resident_bytes = 0);

}  // namespace fdp::isolated
