#pragma once
// The decision step's two inner loops, written once and compiled twice (baseline x86-64 and
// x86-64-v3, picked at load time), without FMA contraction, so that both versions round
// exactly alike: a model trained on one machine scores the same on another.
#include <cstddef>

#include "reach/core/filter.hpp"

namespace reach::core::kernels {

// out(j, c) = Σ_τ x(c, τ) · y(j, τ), τ = 0..len−1. Column-major throughout:
// x: (p, len), column stride p; y: (nref, len), column stride nref; out: (nref, p), column stride nref.
void block_product(const double* x, std::ptrdiff_t p, const double* y, std::ptrdiff_t nref, std::ptrdiff_t len,
                   double* out);

// out(b, a) = Σ_τ x(a, τ) · x(b, τ): the (p, p) Gram matrix of x: (p, len), column-major.
void gram(const double* x, std::ptrdiff_t p, std::ptrdiff_t len, double* out);

// The cascade of sections over samples, in place: sample t of channel c at data[t·stride + c]
// (stride = n_channels for a column-major (n_channels, n_samples) matrix; a negative stride
// from its last column filters backwards), z (n_channels, 2·n_sections) column-major holds
// [z0, z1] of each section and is carried.
void run_sections(const Sos& sos, double* z, double* data, std::ptrdiff_t n_channels, std::ptrdiff_t n_samples,
                  std::ptrdiff_t stride);

}  // namespace reach::core::kernels
