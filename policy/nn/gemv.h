#pragma once
// y = x W (+ b) for one row x [len] and a row-major W [len, out]: the batch-1 inference
// kernel of StackedLinear. Dispatched at run time to an AVX2+FMA build when the CPU has it
// (the rest of fdp is compiled for the baseline x86-64 ISA).
#include <cstdint>

namespace fdp::policy::nn {

void gemv_row(const float* x, const float* w, const float* bias, float* y, int64_t len,
              int64_t out);

namespace detail {
void gemv_row_generic(const float* x, const float* w, const float* bias, float* y, int64_t len,
                      int64_t out);
void gemv_row_avx2(const float* x, const float* w, const float* bias, float* y, int64_t len,
                   int64_t out);
}  // namespace detail

}  // namespace fdp::policy::nn
