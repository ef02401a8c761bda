// Compiled with -mavx2 -mfma (see policy/CMakeLists.txt); only called when the CPU has both.
// Everything here has internal linkage on purpose: an inline function or template shared
// with the baseline build would be merged by the linker into one instantiation and lose
// either the speed or the safety.
#include <immintrin.h>

#include "policy/nn/kernels.h"

namespace fdp::policy::nn {
namespace {

// A tile of NB rows x NV vectors (8 floats each) of y, accumulated in registers over all of
// len: each weight vector loaded once serves NB rows, and NB * NV independent FMA chains hide
// the FMA latency (one row needs NV = 8 to keep both FMA units busy).
template <int NB, int NV>
void tile(const float* x, int64_t len, const float* w, const float* bias, float* y, int64_t out,
          int64_t o0) {
  __m256 acc[NB][NV];
  for (int v = 0; v < NV; ++v) {
    const __m256 b0 = bias ? _mm256_loadu_ps(bias + o0 + 8 * v) : _mm256_setzero_ps();
    for (int b = 0; b < NB; ++b) acc[b][v] = b0;
  }
  const float* wp = w + o0;
  for (int64_t i = 0; i < len; ++i, wp += out) {
    __m256 wv[NV];
    for (int v = 0; v < NV; ++v) wv[v] = _mm256_loadu_ps(wp + 8 * v);
    for (int b = 0; b < NB; ++b) {
      const __m256 xb = _mm256_broadcast_ss(x + b * len + i);
      for (int v = 0; v < NV; ++v) acc[b][v] = _mm256_fmadd_ps(xb, wv[v], acc[b][v]);
    }
  }
  for (int b = 0; b < NB; ++b) {
    for (int v = 0; v < NV; ++v) _mm256_storeu_ps(y + b * out + o0 + 8 * v, acc[b][v]);
  }
}

// NB rows across all of out: widest tiles first, then single vectors, then scalars.
template <int NB, int NV>
void rows_block(const float* x, int64_t len, const float* w, const float* bias, float* y,
                int64_t out) {
  int64_t o = 0;
  for (; o + 8 * NV <= out; o += 8 * NV) tile<NB, NV>(x, len, w, bias, y, out, o);
  for (; o + 8 <= out; o += 8) tile<NB, 1>(x, len, w, bias, y, out, o);
  for (; o < out; ++o) {
    for (int b = 0; b < NB; ++b) {
      float acc = bias ? bias[o] : 0.f;
      for (int64_t i = 0; i < len; ++i) acc += x[b * len + i] * w[i * out + o];
      y[b * out + o] = acc;
    }
  }
}

void small_gemm_avx2(const float* x, int64_t rows, const float* w, const float* bias, float* y,
                     int64_t len, int64_t out) {
  int64_t r = 0;
  for (; r + 4 <= rows; r += 4) rows_block<4, 2>(x + r * len, len, w, bias, y + r * out, out);
  switch (rows - r) {
    case 3:
      rows_block<3, 2>(x + r * len, len, w, bias, y + r * out, out);
      break;
    case 2:
      rows_block<2, 4>(x + r * len, len, w, bias, y + r * out, out);
      break;
    case 1:
      rows_block<1, 8>(x + r * len, len, w, bias, y + r * out, out);
      break;
    default:
      break;
  }
}

// NP panels x NB rows over a packed W: 2 vectors per panel row, NP * NB * 2 accumulators,
// NP sequential weight streams.
template <int NB, int NP>
void packed_tile(const float* x, int64_t len, const float* panels, const float* bias, float* y,
                 int64_t out, int64_t p0, bool accumulate) {
  // One flat array with constant indices, fully unrolled: GCC keeps it in registers (a nested
  // array is spilled to the stack on every iteration).
  constexpr int kAcc = NB * NP * 2;
  __m256 acc[kAcc];
#pragma GCC unroll 16
  for (int a = 0; a < kAcc; ++a) acc[a] = _mm256_setzero_ps();
  const float* wp = panels + p0 * len * kPanel;
  const int64_t panel_stride = len * kPanel;
  for (int64_t i = 0; i < len; ++i, wp += kPanel) {
    __m256 wv[NP * 2];
#pragma GCC unroll 16
    for (int p = 0; p < NP; ++p) {
      wv[2 * p] = _mm256_loadu_ps(wp + p * panel_stride);
      wv[2 * p + 1] = _mm256_loadu_ps(wp + p * panel_stride + 8);
    }
#pragma GCC unroll 16
    for (int b = 0; b < NB; ++b) {
      const __m256 xb = _mm256_broadcast_ss(x + b * len + i);
#pragma GCC unroll 16
      for (int v = 0; v < NP * 2; ++v)
        acc[b * NP * 2 + v] = _mm256_fmadd_ps(xb, wv[v], acc[b * NP * 2 + v]);
    }
  }
  alignas(32) float tmp[kAcc * 8];
#pragma GCC unroll 16
  for (int a = 0; a < kAcc; ++a) _mm256_store_ps(tmp + 8 * a, acc[a]);
  for (int b = 0; b < NB; ++b) {
    for (int p = 0; p < NP; ++p) {
      const int64_t o0 = (p0 + p) * kPanel;
      const float* t = tmp + (b * NP + p) * 2 * 8;
      for (int64_t c = 0; c < kPanel && o0 + c < out; ++c)
        y[b * out + o0 + c] =
            (accumulate ? y[b * out + o0 + c] : 0.f) + t[c] + (bias ? bias[o0 + c] : 0.f);
    }
  }
}

// NB rows across every panel: NP panels at a time, then one.
template <int NB, int NP>
void packed_rows(const float* x, const float* w, int64_t len, int64_t out, const float* bias,
                 float* y, bool accumulate) {
  const int64_t panels = (out + kPanel - 1) / kPanel;
  int64_t p = 0;
  for (; p + NP <= panels; p += NP) packed_tile<NB, NP>(x, len, w, bias, y, out, p, accumulate);
  for (; p < panels; ++p) packed_tile<NB, 1>(x, len, w, bias, y, out, p, accumulate);
}

void packed_gemm_avx2(const float* x, int64_t rows, const float* w, int64_t len, int64_t out,
                      const float* bias, float* y, bool accumulate) {
  int64_t r = 0;
  for (; r + 4 <= rows; r += 4)
    packed_rows<4, 1>(x + r * len, w, len, out, bias, y + r * out, accumulate);
  switch (rows - r) {
    case 3:
      packed_rows<3, 1>(x + r * len, w, len, out, bias, y + r * out, accumulate);
      break;
    case 2:
      packed_rows<2, 2>(x + r * len, w, len, out, bias, y + r * out, accumulate);
      break;
    case 1:
      packed_rows<1, 4>(x + r * len, w, len, out, bias, y + r * out, accumulate);
      break;
    default:
      break;
  }
}

// e^x for x in [-88, 88] (Cephes' expf: range reduction by ln 2, degree-5 polynomial;
// relative error ~1e-7).
__m256 exp256(__m256 x) {
  x = _mm256_min_ps(_mm256_max_ps(x, _mm256_set1_ps(-88.0f)), _mm256_set1_ps(88.0f));
  const __m256 fx = _mm256_round_ps(_mm256_mul_ps(x, _mm256_set1_ps(1.44269504088896341f)),
                                    _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  __m256 r = _mm256_fnmadd_ps(fx, _mm256_set1_ps(0.693359375f), x);
  r = _mm256_fnmadd_ps(fx, _mm256_set1_ps(-2.12194440e-4f), r);
  __m256 p = _mm256_set1_ps(1.9875691500e-4f);
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.3981999507e-3f));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(8.3334519073e-3f));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(4.1665795894e-2f));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.6666665459e-1f));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(5.0000001201e-1f));
  p = _mm256_fmadd_ps(p, _mm256_mul_ps(r, r), _mm256_add_ps(r, _mm256_set1_ps(1.f)));
  const __m256i e =
      _mm256_slli_epi32(_mm256_add_epi32(_mm256_cvtps_epi32(fx), _mm256_set1_epi32(127)), 23);
  return _mm256_mul_ps(p, _mm256_castsi256_ps(e));
}

// mish(x) = x tanh(log(1 + e^x)) = x n / (n + 2) with n = e^x (e^x + 2): one exponential.
// Above 20 torch's softplus returns x and tanh(x) rounds to 1, so mish(x) = x.
__m256 mish256(__m256 v) {
  const __m256 two = _mm256_set1_ps(2.f), twenty = _mm256_set1_ps(20.f);
  const __m256 e = exp256(_mm256_min_ps(v, twenty));
  const __m256 n = _mm256_mul_ps(e, _mm256_add_ps(e, two));
  const __m256 m = _mm256_div_ps(_mm256_mul_ps(v, n), _mm256_add_ps(n, two));
  return _mm256_blendv_ps(m, v, _mm256_cmp_ps(v, twenty, _CMP_GT_OQ));
}

// The tail goes through a padded vector rather than <cmath>, whose inline functions this
// file must not instantiate (see the top).
void mish_avx2(const float* x, float* y, int64_t n) {
  int64_t i = 0;
  for (; i + 8 <= n; i += 8) _mm256_storeu_ps(y + i, mish256(_mm256_loadu_ps(x + i)));
  if (i < n) {
    alignas(32) float pad[8] = {};
    for (int64_t j = i; j < n; ++j) pad[j - i] = x[j];
    _mm256_store_ps(pad, mish256(_mm256_load_ps(pad)));
    for (int64_t j = i; j < n; ++j) y[j] = pad[j - i];
  }
}

}  // namespace

namespace detail {
Kernels avx2_kernels() { return {small_gemm_avx2, mish_avx2, packed_gemm_avx2}; }
}  // namespace detail

}  // namespace fdp::policy::nn
