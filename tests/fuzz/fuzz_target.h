#pragma once
// A fuzz target is a libFuzzer entry point plus the seed inputs it starts from. Built with
// FDP_FUZZ=ON (clang, tests/fuzz/run.sh) it is a libFuzzer binary; in the default build the same
// target links replay_main.cc and ctest runs it over its committed corpus (tests/fuzz/corpus/),
// which holds the seeds and every crasher found, so a fixed bug stays fixed.
//
// Contract of every target: hostile bytes may be refused with fdp::Error (a named error), and
// nothing else may happen: no other exception, crash, hang, leak or unbounded allocation.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace fdp::fuzz {
// Valid (or nearly valid) inputs to start from; replay_main --write-seeds DIR writes them.
std::vector<std::string> seeds();
}  // namespace fdp::fuzz
