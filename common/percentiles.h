#pragma once
// Percentiles over a window of recent samples (latencies, reply times). Not thread-safe.
#include <algorithm>
#include <cstddef>
#include <vector>

namespace fdp {

class RecentSamples {
 public:
  explicit RecentSamples(size_t capacity = 4096) : capacity_(capacity) {}

  void add(double value) {
    if (values_.size() < capacity_) {
      values_.push_back(value);
    } else {
      values_[next_] = value;
    }
    next_ = (next_ + 1) % capacity_;
    ++count_;
  }
  // q in [0, 1] (nearest rank); 0 when empty.
  double percentile(double q) const {
    if (values_.empty()) return 0;
    std::vector<double> v = values_;
    const size_t i = std::min(v.size() - 1, static_cast<size_t>(q * double(v.size() - 1) + 0.5));
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(i), v.end());
    return v[i];
  }
  size_t count() const { return count_; }  // all samples ever added
  bool empty() const { return values_.empty(); }

 private:
  size_t capacity_;
  size_t next_ = 0, count_ = 0;
  std::vector<double> values_;
};

}  // namespace fdp
