#pragma once
// Confidence intervals for success rates (evaluation tables and plots).
#include <cmath>
#include <utility>

namespace fdp {

// 95% Wilson score interval of a binomial proportion: well-behaved at 0/n and n/n, unlike the
// normal approximation. (0, 1) when n == 0.
inline std::pair<double, double> wilson_interval(long successes, long n, double z = 1.959964) {
  if (n <= 0) return {0.0, 1.0};
  const double p = double(successes) / double(n), z2 = z * z;
  const double centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
  const double half = z * std::sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n)) / (1.0 + z2 / n);
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

}  // namespace fdp
