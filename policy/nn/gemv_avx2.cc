// Compiled with -mavx2 -mfma (see policy/CMakeLists.txt); only called when the CPU has both.
// Hand-written on purpose: a template shared with the generic build (Eigen's, say) would be
// merged by the linker into one instantiation and lose either the speed or the safety.
#include <immintrin.h>

#include "policy/nn/gemv.h"

namespace fdp::policy::nn::detail {

void gemv_row_avx2(const float* x, const float* w, const float* bias, float* y, int64_t len,
                   int64_t out) {
  const int64_t vec = out / 8 * 8;
  for (int64_t o = 0; o < out; ++o) y[o] = bias ? bias[o] : 0.f;
  int64_t i = 0;
  // Four input rows per pass: one load/store of y per four FMAs.
  for (; i + 4 <= len; i += 4) {
    const __m256 x0 = _mm256_set1_ps(x[i]), x1 = _mm256_set1_ps(x[i + 1]);
    const __m256 x2 = _mm256_set1_ps(x[i + 2]), x3 = _mm256_set1_ps(x[i + 3]);
    const float* w0 = w + i * out;
    const float* w1 = w0 + out;
    const float* w2 = w1 + out;
    const float* w3 = w2 + out;
    for (int64_t o = 0; o < vec; o += 8) {
      __m256 acc = _mm256_loadu_ps(y + o);
      acc = _mm256_fmadd_ps(x0, _mm256_loadu_ps(w0 + o), acc);
      acc = _mm256_fmadd_ps(x1, _mm256_loadu_ps(w1 + o), acc);
      acc = _mm256_fmadd_ps(x2, _mm256_loadu_ps(w2 + o), acc);
      acc = _mm256_fmadd_ps(x3, _mm256_loadu_ps(w3 + o), acc);
      _mm256_storeu_ps(y + o, acc);
    }
    for (int64_t o = vec; o < out; ++o) {
      y[o] += x[i] * w0[o] + x[i + 1] * w1[o] + x[i + 2] * w2[o] + x[i + 3] * w3[o];
    }
  }
  for (; i < len; ++i) {
    const __m256 xi = _mm256_set1_ps(x[i]);
    const float* wr = w + i * out;
    for (int64_t o = 0; o < vec; o += 8) {
      _mm256_storeu_ps(y + o, _mm256_fmadd_ps(xi, _mm256_loadu_ps(wr + o), _mm256_loadu_ps(y + o)));
    }
    for (int64_t o = vec; o < out; ++o) y[o] += x[i] * wr[o];
  }
}

}  // namespace fdp::policy::nn::detail
