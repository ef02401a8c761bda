#pragma once
// fmt support for tensor shapes, so errors can print "expected [B, 2, 39], got [8, 2, 38]".
#include <c10/util/ArrayRef.h>
#include <fmt/format.h>

template <>
struct fmt::formatter<c10::IntArrayRef> : fmt::formatter<std::string_view> {
  template <typename Ctx>
  auto format(c10::IntArrayRef a, Ctx& ctx) const {
    std::string s = "[";
    for (size_t i = 0; i < a.size(); ++i) s += (i ? ", " : "") + std::to_string(a[i]);
    s += "]";
    return fmt::formatter<std::string_view>::format(s, ctx);
  }
};
