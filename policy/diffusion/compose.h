#pragma once
// The composition sum_i w[b, i] eps_i[b] on raw float buffers: what policy::compose runs on
// a stacked tensor, and what the router runs on its actors' replies as they arrived (no tensor
// per reply). Kept apart from sampler.h so the router's step path needs no LibTorch types.
#include <cstdint>

namespace fdp::policy {

// out [rows, chunk] = sum_i weights[r, i] * eps[i][r, chunk] over n components, accumulated
// component after component (the order fixes the float rounding); weights [rows, n] row-major.
void compose_into(const float* const* eps, int64_t n, const float* weights, int64_t rows,
                  int64_t chunk, float* out);

}  // namespace fdp::policy
