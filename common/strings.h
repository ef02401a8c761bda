#pragma once
// Command-line lists: "a,b,,c" -> {a, b, c} (empty items dropped).
#include <string>
#include <vector>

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

}  // namespace fdp
