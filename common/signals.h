#pragma once
// Termination signals for long-running processes. Call block_termination_signals() first in
// main(), before any thread exists (middleware threads inherit the mask), so SIGINT/SIGTERM are
// only ever taken by wait_for_termination() on the thread that asks.
#include <chrono>
#include <optional>

namespace fdp::signals {

void block_termination_signals();

// The signal (SIGINT or SIGTERM) received within `timeout`, or nullopt.
std::optional<int> wait_for_termination(std::chrono::milliseconds timeout);

}  // namespace fdp::signals
