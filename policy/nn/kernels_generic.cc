#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "policy/nn/kernels.h"

namespace fdp::policy::nn {
namespace {

void small_gemm_generic(const float* x, int64_t rows, const float* w, const float* bias, float* y,
                        int64_t len, int64_t out) {
  for (int64_t r = 0; r < rows; ++r) {
    float* yr = y + r * out;
    const float* xr = x + r * len;
    if (bias) {
      std::copy(bias, bias + out, yr);
    } else {
      std::fill(yr, yr + out, 0.f);
    }
    for (int64_t i = 0; i < len; ++i) {
      const float xi = xr[i];
      const float* wr = w + i * out;
      for (int64_t o = 0; o < out; ++o) yr[o] += xi * wr[o];
    }
  }
}

void mish_generic(const float* x, float* y, int64_t n) {
  // torch::softplus returns x itself above its threshold of 20.
  for (int64_t i = 0; i < n; ++i) {
    const float v = x[i];
    y[i] = v * std::tanh(v > 20.f ? v : std::log1p(std::exp(v)));
  }
}

void packed_gemm_generic(const float* x, int64_t rows, const float* panels, int64_t len,
                         int64_t out, const float* bias, float* y, bool accumulate) {
  for (int64_t r = 0; r < rows; ++r) {
    for (int64_t p = 0; p * kPanel < out; ++p) {
      float acc[kPanel] = {};
      const float* panel = panels + p * len * kPanel;
      for (int64_t i = 0; i < len; ++i) {
        const float xi = x[r * len + i];
        for (int64_t c = 0; c < kPanel; ++c) acc[c] += xi * panel[i * kPanel + c];
      }
      for (int64_t c = 0; c < kPanel && p * kPanel + c < out; ++c)
        y[r * out + p * kPanel + c] = (accumulate ? y[r * out + p * kPanel + c] : 0.f) + acc[c] +
                                      (bias ? bias[p * kPanel + c] : 0.f);
    }
  }
}

}  // namespace

PackedMatrix pack(const float* w, int64_t len, int64_t out) {
  PackedMatrix m;
  m.len = len;
  m.out = out;
  const int64_t panels = (out + kPanel - 1) / kPanel;
  m.panels.assign(static_cast<size_t>(panels * len * kPanel), 0.f);
  for (int64_t p = 0; p < panels; ++p) {
    for (int64_t i = 0; i < len; ++i) {
      for (int64_t c = 0; c < kPanel && p * kPanel + c < out; ++c)
        m.panels[(p * len + i) * kPanel + c] = w[i * out + p * kPanel + c];
    }
  }
  return m;
}

void packed_gemm(const float* x, int64_t rows, const PackedMatrix& w, const float* bias, float* y,
                 bool accumulate) {
  detail::kernels().packed_gemm(x, rows, w.panels.data(), w.len, w.out, bias, y, accumulate);
}

// FDP_KERNELS: "off" (LibTorch everywhere), "generic" (no AVX2 build), anything else: default.
static bool kernels_env_is(const char* mode) {
  const char* env = std::getenv("FDP_KERNELS");
  return env && std::strcmp(env, mode) == 0;
}

namespace detail {

Kernels generic_kernels() { return {small_gemm_generic, mish_generic, packed_gemm_generic}; }

const Kernels& kernels() {
  static const Kernels k = [] {
    const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    return avx2 && !kernels_env_is("generic") ? avx2_kernels() : generic_kernels();
  }();
  return k;
}

}  // namespace detail

namespace {
std::atomic<bool>& enabled_flag() {
  static std::atomic<bool> on = !kernels_env_is("off");
  return on;
}
}  // namespace

bool kernels_enabled() { return enabled_flag().load(std::memory_order_relaxed); }
void enable_kernels(bool on) { enabled_flag().store(on); }

void small_gemm(const float* x, int64_t rows, const float* w, const float* bias, float* y,
                int64_t len, int64_t out) {
  detail::kernels().small_gemm(x, rows, w, bias, y, len, out);
}

void mish(const float* x, float* y, int64_t n) { detail::kernels().mish(x, y, n); }

PackedConv1d pack_conv1d(const float* weight, const float* bias, int64_t in, int64_t out,
                         int64_t kernel, int64_t stride, int64_t padding, bool transposed) {
  PackedConv1d p;
  p.bias = bias;
  p.in = in;
  p.out = out;
  p.stride = stride;
  p.padding = padding;
  p.transposed = transposed;
  std::vector<float> tap(static_cast<size_t>(in * out));
  for (int64_t t = 0; t < kernel; ++t) {
    for (int64_t i = 0; i < in; ++i) {
      for (int64_t o = 0; o < out; ++o) {
        tap[i * out + o] =
            transposed ? weight[(i * out + o) * kernel + t] : weight[(o * in + i) * kernel + t];
      }
    }
    p.taps.push_back(pack(tap.data(), in, out));
  }
  return p;
}

int64_t PackedConv1d::out_len(int64_t len) const {
  const int64_t kernel = static_cast<int64_t>(taps.size());
  return transposed ? (len - 1) * stride - 2 * padding + kernel
                    : (len + 2 * padding - kernel) / stride + 1;
}

void PackedConv1d::apply(const float* x, int64_t len, float* y) const {
  const int64_t lo = out_len(len), kernel = static_cast<int64_t>(taps.size());
  for (int64_t l = 0; l < lo; ++l) std::copy(bias, bias + out, y + l * out);
  std::vector<float> tmp;
  for (int64_t t = 0; t < kernel; ++t) {
    if (transposed) {
      // Input position i lands on output position i * stride + t - padding.
      tmp.resize(static_cast<size_t>(len * out));
      packed_gemm(x, len, taps[t], nullptr, tmp.data());
      for (int64_t i = 0; i < len; ++i) {
        const int64_t o = i * stride + t - padding;
        if (o < 0 || o >= lo) continue;
        for (int64_t c = 0; c < out; ++c) y[o * out + c] += tmp[i * out + c];
      }
    } else if (stride == 1) {
      // Output positions whose input position l + t - padding exists: one contiguous block.
      const int64_t l0 = std::max<int64_t>(0, padding - t);
      const int64_t l1 = std::min(lo, len + padding - t);
      if (l1 > l0) {
        packed_gemm(x + (l0 + t - padding) * in, l1 - l0, taps[t], nullptr, y + l0 * out,
                    /*accumulate=*/true);
      }
    } else {
      tmp.assign(static_cast<size_t>(lo * in), 0.f);
      for (int64_t l = 0; l < lo; ++l) {
        const int64_t src = l * stride + t - padding;
        if (src >= 0 && src < len) std::copy(x + src * in, x + (src + 1) * in, tmp.data() + l * in);
      }
      packed_gemm(tmp.data(), lo, taps[t], nullptr, y, /*accumulate=*/true);
    }
  }
}

void group_norm(const float* x, int64_t len, int64_t channels, int64_t groups, const float* gamma,
                const float* beta, float* y) {
  const int64_t per = channels / groups;
  for (int64_t g = 0; g < groups; ++g) {
    double sum = 0, sq = 0;
    for (int64_t l = 0; l < len; ++l)
      for (int64_t c = g * per; c < (g + 1) * per; ++c) sum += x[l * channels + c];
    const double n = static_cast<double>(len * per), mean = sum / n;
    for (int64_t l = 0; l < len; ++l) {
      for (int64_t c = g * per; c < (g + 1) * per; ++c) {
        const double d = x[l * channels + c] - mean;
        sq += d * d;
      }
    }
    const float m = static_cast<float>(mean);
    const float inv = static_cast<float>(1.0 / std::sqrt(sq / n + 1e-5));
    for (int64_t l = 0; l < len; ++l) {
      for (int64_t c = g * per; c < (g + 1) * per; ++c)
        y[l * channels + c] = (x[l * channels + c] - m) * inv * gamma[c] + beta[c];
    }
  }
}

// Layer norm over n features is group norm of one position in one group.
void layer_norm(const float* x, const float* gamma, const float* beta, float* y, int64_t n) {
  group_norm(x, 1, n, 1, gamma, beta, y);
}

}  // namespace fdp::policy::nn
