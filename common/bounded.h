#pragma once
// State kept per key a peer chooses (a router id, a statistics source) must not grow with the
// number of keys a hostile peer can invent: before a new key goes in, make_room drops the
// entries used least recently until the map holds fewer than `capacity`.
#include <algorithm>
#include <cstddef>

namespace fdp::bounded {

// `used(value)` gives a value's last use (anything ordered); `m` is a std::map-like container.
template <class Map, class Used>
void make_room(Map& m, size_t capacity, Used used) {
  while (!m.empty() && m.size() >= capacity) {
    m.erase(std::min_element(m.begin(), m.end(), [&](const auto& a, const auto& b) {
      return used(a.second) < used(b.second);
    }));
  }
}

}  // namespace fdp::bounded
