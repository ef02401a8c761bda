#include "policy/nn/gemv.h"

#include <algorithm>

namespace fdp::policy::nn {

namespace detail {
// Row-major W: accumulate x[i] * W[i, :] into y, which stays in L1 for any layer we build.
void gemv_row_generic(const float* x, const float* w, const float* bias, float* y, int64_t len,
                      int64_t out) {
  if (bias) {
    std::copy(bias, bias + out, y);
  } else {
    std::fill(y, y + out, 0.f);
  }
  for (int64_t i = 0; i < len; ++i) {
    const float xi = x[i];
    const float* wr = w + i * out;
    for (int64_t o = 0; o < out; ++o) y[o] += xi * wr[o];
  }
}
}  // namespace detail

void gemv_row(const float* x, const float* w, const float* bias, float* y, int64_t len,
              int64_t out) {
  static const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  (avx2 ? detail::gemv_row_avx2 : detail::gemv_row_generic)(x, w, bias, y, len, out);
}

}  // namespace fdp::policy::nn
