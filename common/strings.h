#pragma once
// Command-line values: lists "a,b,,c" -> {a, b, c} (empty items dropped); image sizes "WxH".
#include <cstdio>
#include <string>
#include <vector>

#include "common/error.h"

namespace fdp {

inline std::vector<std::string> split_list(const std::string& s, char sep = ',') {
  std::vector<std::string> out;
  size_t start = 0;
  while (start <= s.size()) {
    const size_t at = s.find(sep, start);
    auto item = s.substr(start, at == std::string::npos ? std::string::npos : at - start);
    if (!item.empty()) out.push_back(std::move(item));
    if (at == std::string::npos) break;
    start = at + 1;
  }
  return out;
}

// "WxH" with both sides in 1..4096 into *w, *h; "" leaves them unchanged.
inline void parse_image_size(const std::string& s, int* w, int* h) {
  if (s.empty()) return;
  int a = 0, b = 0;
  char rest = 0;
  if (std::sscanf(s.c_str(), "%dx%d%c", &a, &b, &rest) != 2 || a <= 0 || b <= 0 || a > 4096 ||
      b > 4096)
    fail("image size must be WxH within 1..4096 (e.g. 84x84), got '{}'", s);
  *w = a, *h = b;
}

}  // namespace fdp
