#pragma once
// Errors for bad user input: exceptions whose message carries the offending values and where
// they came from ("checkpoint m.pb, module component.2: expected arch hash 12ab, got 34cd").
// Programmer bugs use FDP_ASSERT (always on: a wrong answer is worse than a crash).
#include <fmt/format.h>

#include <stdexcept>
#include <string>

namespace fdp {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

// Input that cannot be used: a file, a config field, a message, a dimension.
class InputError : public Error {
 public:
  using Error::Error;
};

template <typename... Args>
[[noreturn]] void fail(fmt::format_string<Args...> f, Args&&... args) {
  throw InputError(fmt::format(f, std::forward<Args>(args)...));
}

[[noreturn]] void assert_failed(const char* expr, const char* file, int line,
                                const std::string& msg);

}  // namespace fdp

#define FDP_ASSERT(cond, ...)                                                               \
  do {                                                                                      \
    if (!(cond)) ::fdp::assert_failed(#cond, __FILE__, __LINE__, fmt::format(__VA_ARGS__)); \
  } while (0)
