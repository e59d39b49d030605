#include "kernels.hpp"

#include <algorithm>
#include <cstring>

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
// Two clones: the baseline and AVX2 (x86-64-v3). Sanitizer builds keep one version.
#define REACH_CLONES __attribute__((target_clones("default", "arch=x86-64-v3")))
#else
#define REACH_CLONES
#endif

namespace reach::core::kernels {
namespace {
// Four doubles: one AVX2 register, or two SSE2 ones on the baseline.
typedef double v4d __attribute__((vector_size(32)));

__attribute__((always_inline)) inline v4d load4(const double* p) {
  v4d v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
__attribute__((always_inline)) inline void store4(double* p, v4d v) { std::memcpy(p, &v, sizeof v); }
__attribute__((always_inline)) inline v4d splat(double a) { return v4d{a, a, a, a}; }
}  // namespace

namespace {
// out rows j..j+8·kJ of channels c..c+kC: kC × 2·kJ accumulators of 4, enough of them in flight
// to keep both vector adders busy (an add's latency is 3 cycles).
template <int kC, int kJ>
__attribute__((always_inline)) inline void tile(const double* x, std::ptrdiff_t p, const double* y, std::ptrdiff_t ldy,
                                                std::ptrdiff_t nref, std::ptrdiff_t len, double* out, std::ptrdiff_t c,
                                                std::ptrdiff_t j) {
  // Fully unrolled (the pragmas), or the accumulators would live on the stack.
  v4d acc[kC][2 * kJ];
#pragma GCC unroll 8
  for (int a = 0; a < kC; ++a)
#pragma GCC unroll 8
    for (int b = 0; b < 2 * kJ; ++b) acc[a][b] = splat(0);
  for (std::ptrdiff_t t = 0; t < len; ++t) {
    const double* yt = y + t * ldy + j;
    v4d yv[2 * kJ];
#pragma GCC unroll 8
    for (int b = 0; b < 2 * kJ; ++b) yv[b] = load4(yt + 4 * b);
#pragma GCC unroll 8
    for (int a = 0; a < kC; ++a) {
      const v4d xv = splat(x[t * p + c + a]);
#pragma GCC unroll 8
      for (int b = 0; b < 2 * kJ; ++b) acc[a][b] += xv * yv[b];
    }
  }
#pragma GCC unroll 8
  for (int a = 0; a < kC; ++a)
#pragma GCC unroll 8
    for (int b = 0; b < 2 * kJ; ++b) store4(out + (c + a) * nref + j + 4 * b, acc[a][b]);
}
}  // namespace

namespace {
// out(j, c) for references j < n_tiled (a multiple of 8) and every channel c: the tiles.
__attribute__((always_inline)) inline void tiles(const double* x, std::ptrdiff_t p, const double* y, std::ptrdiff_t ldy,
                                                 std::ptrdiff_t nref, std::ptrdiff_t n_tiled, std::ptrdiff_t len,
                                                 double* out) {
  std::ptrdiff_t c = 0;
  for (; c + 4 <= p; c += 4)
    for (std::ptrdiff_t j = 0; j < n_tiled; j += 8) tile<4, 1>(x, p, y, ldy, nref, len, out, c, j);
  for (; c < p; ++c) {
    std::ptrdiff_t j = 0;
    for (; j + 16 <= n_tiled; j += 16) tile<1, 2>(x, p, y, ldy, nref, len, out, c, j);
    for (; j < n_tiled; j += 8) tile<1, 1>(x, p, y, ldy, nref, len, out, c, j);
  }
}

__attribute__((always_inline)) inline double dot(const double* x, std::ptrdiff_t ldx, const double* y, std::ptrdiff_t ldy,
                                                 std::ptrdiff_t len) {
  double s = 0;
  for (std::ptrdiff_t t = 0; t < len; ++t) s += x[t * ldx] * y[t * ldy];
  return s;
}
}  // namespace

REACH_CLONES
void block_product(const double* x, std::ptrdiff_t p, const double* y, std::ptrdiff_t nref, std::ptrdiff_t len,
                   double* out) {
  // Vectorised along the references (contiguous in each column of y). Every output is one
  // sum over τ in order, whatever the tile, so all paths round alike.
  const std::ptrdiff_t n_tiled = nref / 8 * 8;
  tiles(x, p, y, nref, nref, n_tiled, len, out);
  for (std::ptrdiff_t c = 0; c < p; ++c)
    for (std::ptrdiff_t j = n_tiled; j < nref; ++j) out[c * nref + j] = dot(x + c, p, y + j, nref, len);
}

REACH_CLONES
void gram(const double* x, std::ptrdiff_t p, std::ptrdiff_t len, double* out) {
  // The tiles give G(a, b) for b below the last multiple of 8; the rest follows by symmetry,
  // but for the few pairs with both a and b past it.
  const std::ptrdiff_t n_tiled = p / 8 * 8;
  tiles(x, p, x, p, p, n_tiled, len, out);
  for (std::ptrdiff_t a = 0; a < p; ++a)
    for (std::ptrdiff_t b = n_tiled; b < p; ++b)
      out[a * p + b] = a < n_tiled ? out[b * p + a] : dot(x + a, p, x + b, p, len);
}

namespace {
// One group of channels through all sections, sample by sample, the state in registers: each
// section's recurrence is a short chain, and the sections of one sample and the next overlap
// in the pipeline. V is v4d (4 channels) or double (1 channel: a partial vector would go
// through memory every sample). kSections > 0 fixes the count at compile time.
template <typename V, int kSections>
__attribute__((always_inline)) inline void run_group(const Biquad* sos, int n_sections, double* z, double* data,
                                                     std::ptrdiff_t n_channels, std::ptrdiff_t n_samples,
                                                     std::ptrdiff_t stride, std::ptrdiff_t c0) {
  constexpr int kMax = kSections > 0 ? kSections : 32;
  constexpr bool kVec = sizeof(V) > sizeof(double);
  const int ns = kSections > 0 ? kSections : n_sections;
  auto ld = [](const double* p) -> V {
    if constexpr (kVec) return load4(p); else return *p;
  };
  auto st = [](double* p, V v) {
    if constexpr (kVec) store4(p, v); else *p = v;
  };
  auto bc = [](double a) -> V {
    if constexpr (kVec) return splat(a); else return a;
  };
  V z0[kMax], z1[kMax], b0[kMax], b1[kMax], b2[kMax], a1[kMax], a2[kMax];
  for (int k = 0; k < ns; ++k) {
    z0[k] = ld(z + (2 * k) * n_channels + c0);
    z1[k] = ld(z + (2 * k + 1) * n_channels + c0);
    b0[k] = bc(sos[k].b0), b1[k] = bc(sos[k].b1), b2[k] = bc(sos[k].b2);
    a1[k] = bc(sos[k].a1), a2[k] = bc(sos[k].a2);
  }
  for (std::ptrdiff_t t = 0; t < n_samples; ++t) {
    double* col = data + t * stride + c0;
    V xv = ld(col);
#pragma GCC unroll 8
    for (int k = 0; k < ns; ++k) {
      const V yv = b0[k] * xv + z0[k];
      z0[k] = b1[k] * xv - a1[k] * yv + z1[k];
      z1[k] = b2[k] * xv - a2[k] * yv;
      xv = yv;
    }
    st(col, xv);
  }
  for (int k = 0; k < ns; ++k) {
    st(z + (2 * k) * n_channels + c0, z0[k]);
    st(z + (2 * k + 1) * n_channels + c0, z1[k]);
  }
}

template <typename V>
__attribute__((always_inline)) inline void run_any(const Sos& sos, double* z, double* data, std::ptrdiff_t n_channels,
                                                   std::ptrdiff_t n_samples, std::ptrdiff_t stride, std::ptrdiff_t c0) {
  const int ns = static_cast<int>(sos.size());
  switch (ns) {  // the usual cascades: band-pass of order 4 + notch, 10th-order high-pass
    case 5: run_group<V, 5>(sos.data(), ns, z, data, n_channels, n_samples, stride, c0); break;
    case 4: run_group<V, 4>(sos.data(), ns, z, data, n_channels, n_samples, stride, c0); break;
    default:
      if (ns <= 32) {
        run_group<V, 0>(sos.data(), ns, z, data, n_channels, n_samples, stride, c0);
      } else {  // longer cascades: one section at a time through the whole chunk
        for (int k = 0; k < ns; ++k)
          run_group<V, 1>(sos.data() + k, 1, z + 2 * k * n_channels, data, n_channels, n_samples, stride, c0);
      }
  }
}
}  // namespace

REACH_CLONES
void run_sections(const Sos& sos, double* z, double* data, std::ptrdiff_t n_channels, std::ptrdiff_t n_samples,
                  std::ptrdiff_t stride) {
  std::ptrdiff_t c0 = 0;
  for (; c0 + 4 <= n_channels; c0 += 4) run_any<v4d>(sos, z, data, n_channels, n_samples, stride, c0);
  for (; c0 < n_channels; ++c0) run_any<double>(sos, z, data, n_channels, n_samples, stride, c0);
}

}  // namespace reach::core::kernels
