#pragma once
// Medians and percentiles, one definition for every benchmark, statistics message and report:
// linear interpolation between the two nearest order statistics (rank q * (n - 1), as numpy's
// default), so the median of an even count is the mean of the middle two and a "p90" means the
// same wherever it is printed.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace fdp::stats {

// q in [0, 1] (clamped); 0 for no values. Takes a copy: the caller's order is kept.
inline double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  q = std::clamp(q, 0.0, 1.0);
  const double rank = q * double(v.size() - 1);
  const auto lo = static_cast<size_t>(std::floor(rank));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(lo), v.end());
  const double a = v[lo];
  if (hi == lo) return a;
  // The next order statistic is the smallest of those above lo.
  const double b = *std::min_element(v.begin() + static_cast<std::ptrdiff_t>(hi), v.end());
  return a + (rank - double(lo)) * (b - a);
}

inline double median(std::vector<double> v) { return percentile(std::move(v), 0.5); }

// Percentiles over a window of the most recent samples (latencies, reply times). Not
// thread-safe.
class RecentSamples {
 public:
  explicit RecentSamples(size_t capacity = 4096) : capacity_(std::max<size_t>(capacity, 1)) {}

  void add(double value) {
    if (values_.size() < capacity_) {
      values_.push_back(value);
    } else {
      values_[next_] = value;
    }
    next_ = (next_ + 1) % capacity_;
    ++count_;
  }
  double percentile(double q) const { return stats::percentile(values_, q); }
  size_t count() const { return count_; }  // all samples ever added
  bool empty() const { return values_.empty(); }

 private:
  size_t capacity_;
  size_t next_ = 0, count_ = 0;
  std::vector<double> values_;
};

}  // namespace fdp::stats

namespace fdp {
using stats::RecentSamples;
}  // namespace fdp
