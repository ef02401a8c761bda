#pragma once
// Inference kernels for a few rows (batch 1..8 is the common case): plain loops over the
// parameters' own memory, no per-operator dispatch. Dispatched once at run time to an
// AVX2+FMA build when the CPU has it (the rest of fdp is compiled for baseline x86-64).
// LibTorch stays for training and large batches; the switch points are measured in
// bench/policy (docs/bench_policy.md).
#include <cstdint>
#include <vector>

namespace fdp::policy::nn {

// y [rows, out] = x [rows, len] W [len, out] (+ bias [out]); all row-major, contiguous.
void small_gemm(const float* x, int64_t rows, const float* w, const float* bias, float* y,
                int64_t len, int64_t out);

// W [len, out] repacked for small_gemm's tiles: panels of kPanel columns, each stored row
// after row (the last one zero-padded), so a tile streams its weights sequentially instead of
// touching a new cache line every row. Pack once per weight version, multiply many times.
inline constexpr int64_t kPanel = 16;
struct PackedMatrix {
  std::vector<float> panels;  // [ceil(out / kPanel)][len][kPanel]
  int64_t len = 0, out = 0;
};
PackedMatrix pack(const float* w, int64_t len, int64_t out);

// y [rows, out] = x [rows, len] W (+ bias [out]), W packed; added to y when `accumulate`.
void packed_gemm(const float* x, int64_t rows, const PackedMatrix& w, const float* bias, float* y,
                 bool accumulate = false);

// A 1-D convolution (or transposed convolution) of one sample, one packed [in, out] matrix
// per tap, applied position-major: x [len, in] -> y [out_len(len), out].
struct PackedConv1d {
  std::vector<PackedMatrix> taps;
  const float* bias = nullptr;  // [out], the layer's own memory
  int64_t in = 0, out = 0, stride = 1, padding = 0;
  bool transposed = false;
  int64_t out_len(int64_t len) const;
  void apply(const float* x, int64_t len, float* y) const;
};
// `weight` is one component's [out, in, kernel] (a convolution, as torch::conv1d) or
// [in, out, kernel] (transposed, as torch::conv_transpose1d).
PackedConv1d pack_conv1d(const float* weight, const float* bias, int64_t in, int64_t out,
                         int64_t kernel, int64_t stride, int64_t padding, bool transposed);

// Group norm of one sample stored position-major, x [len, channels] (channels contiguous):
// `groups` groups of consecutive channels, statistics over the group's channels at every
// position, affine gamma, beta [channels] (eps 1e-5, as torch::group_norm); y may be x.
void group_norm(const float* x, int64_t len, int64_t channels, int64_t groups, const float* gamma,
                const float* beta, float* y);

// y = x * tanh(softplus(x)), elementwise; y may be x.
void mish(const float* x, float* y, int64_t n);

// Layer norm over n features with affine gamma, beta (eps 1e-5, as torch::layer_norm); y may be x.
void layer_norm(const float* x, const float* gamma, const float* beta, float* y, int64_t n);

// Whether inference layers use these kernels at all (default on; FDP_KERNELS=off, or
// enable_kernels(false), keeps every layer on LibTorch: the baseline the tests and the
// benchmarks compare with). FDP_KERNELS=generic keeps the kernels but not their AVX2 build.
bool kernels_enabled();
void enable_kernels(bool on);

namespace detail {
struct Kernels {
  void (*small_gemm)(const float*, int64_t, const float*, const float*, float*, int64_t, int64_t);
  void (*mish)(const float*, float*, int64_t);
  // Raw pointers only: the AVX2 build must not instantiate std::vector's inline members.
  void (*packed_gemm)(const float* x, int64_t rows, const float* panels, int64_t len, int64_t out,
                      const float* bias, float* y, bool accumulate);
};
Kernels generic_kernels();
Kernels avx2_kernels();
// The kernels in use: AVX2 when the CPU has AVX2 and FMA, unless FDP_KERNELS=generic.
const Kernels& kernels();
}  // namespace detail

}  // namespace fdp::policy::nn
