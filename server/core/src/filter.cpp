#include "reach/core/filter.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numbers>
#include <string>
#include <tuple>
#include <utility>

#include "reach/core/errors.hpp"
#include "kernels.hpp"

namespace reach::core {
namespace {

using cd = std::complex<double>;
constexpr double kPi = std::numbers::pi;

struct Zpk {
  std::vector<cd> z, p;
  double k = 1.0;
};

// Analog Butterworth prototype (scipy.signal.buttap): poles on the unit circle, no zeros.
Zpk butter_prototype(int order) {
  Zpk f;
  for (int m = -order + 1; m < order; m += 2)
    f.p.push_back(-std::exp(cd(0.0, kPi * m / (2.0 * order))));
  return f;
}

cd prod(const std::vector<cd>& v, cd offset, double sign) {
  cd r = 1.0;
  for (const cd& x : v) r *= offset + sign * x;
  return r;
}

// The lp2*_zpk transforms of scipy.signal, for a prototype with cut-off 1 rad/s.
Zpk lp2lp(const Zpk& f, double wo) {
  Zpk r;
  for (cd z : f.z) r.z.push_back(z * wo);
  for (cd p : f.p) r.p.push_back(p * wo);
  r.k = f.k * std::pow(wo, static_cast<double>(f.p.size() - f.z.size()));
  return r;
}

Zpk lp2hp(const Zpk& f, double wo) {
  Zpk r;
  for (cd z : f.z) r.z.push_back(wo / z);
  for (cd p : f.p) r.p.push_back(wo / p);
  r.z.resize(r.z.size() + (f.p.size() - f.z.size()), cd(0.0));
  r.k = f.k * (prod(f.z, 0.0, -1.0) / prod(f.p, 0.0, -1.0)).real();
  return r;
}

// The roots s ± √(s² − wo²) of each mapped root s = map(x): all the "+" roots, then the "−" ones
// (scipy's order), appended to out.
template <class Map> void split_roots(const std::vector<cd>& in, double wo, Map map, std::vector<cd>& out) {
  std::vector<cd> lo, hi;
  for (cd x : in) {
    const cd s = map(x);
    const cd root = std::sqrt(s * s - wo * wo);
    lo.push_back(s + root);
    hi.push_back(s - root);
  }
  out.insert(out.end(), lo.begin(), lo.end());
  out.insert(out.end(), hi.begin(), hi.end());
}

Zpk lp2bp(const Zpk& f, double wo, double bw) {
  Zpk r;
  const auto map = [bw](cd x) { return x * (bw / 2.0); };
  split_roots(f.z, wo, map, r.z);
  split_roots(f.p, wo, map, r.p);
  r.z.resize(r.z.size() + (f.p.size() - f.z.size()), cd(0.0));
  r.k = f.k * std::pow(bw, static_cast<double>(f.p.size() - f.z.size()));
  return r;
}

Zpk lp2bs(const Zpk& f, double wo, double bw) {
  Zpk r;
  const auto map = [bw](cd x) { return (bw / 2.0) / x; };
  split_roots(f.z, wo, map, r.z);
  split_roots(f.p, wo, map, r.p);
  const std::size_t degree = f.p.size() - f.z.size();
  for (std::size_t i = 0; i < degree; ++i) r.z.push_back(cd(0.0, wo));
  for (std::size_t i = 0; i < degree; ++i) r.z.push_back(cd(0.0, -wo));
  r.k = f.k * (prod(f.z, 0.0, -1.0) / prod(f.p, 0.0, -1.0)).real();
  return r;
}

// scipy.signal.bilinear_zpk with fs = 2 (frequencies pre-warped accordingly).
Zpk bilinear(const Zpk& f, double fs) {
  const double fs2 = 2.0 * fs;
  Zpk r;
  for (cd z : f.z) r.z.push_back((fs2 + z) / (fs2 - z));
  for (cd p : f.p) r.p.push_back((fs2 + p) / (fs2 - p));
  r.z.resize(r.z.size() + (f.p.size() - f.z.size()), cd(-1.0));
  r.k = f.k * (prod(f.z, fs2, -1.0) / prod(f.p, fs2, -1.0)).real();
  return r;
}

// One root of each conjugate pair (the one with positive imaginary part), then the real
// roots with their imaginary parts cleared, as scipy's _cplxreal: a root counts as real when
// |Im| <= 100·eps·|z|; complex ones sorted by real part then |Im|, real ones ascending.
std::vector<cd> one_of_each_pair(const std::vector<cd>& roots) {
  const double tol = 100.0 * std::numeric_limits<double>::epsilon();
  std::vector<cd> upper, lower, real;
  for (cd r : roots) {
    if (std::abs(r.imag()) <= tol * std::abs(r)) real.emplace_back(r.real(), 0.0);
    else (r.imag() > 0 ? upper : lower).push_back(r);
  }
  if (upper.size() != lower.size()) throw NumericalError("zpk_to_sos: complex roots without conjugates");
  auto by_real_then_imag = [](cd a, cd b) {
    return a.real() != b.real() ? a.real() < b.real() : std::abs(a.imag()) < std::abs(b.imag());
  };
  std::sort(upper.begin(), upper.end(), by_real_then_imag);
  std::sort(real.begin(), real.end(), by_real_then_imag);
  upper.insert(upper.end(), real.begin(), real.end());
  return upper;
}

// Index of the element of `v` nearest to `to` (first on ties), among the real ones, the
// complex ones or all (scipy's _nearest_real_complex_idx); v.size() when there is none.
enum class Which { any, real, complex };
std::size_t nearest(const std::vector<cd>& v, cd to, Which which) {
  std::size_t best = v.size();
  for (std::size_t i = 0; i < v.size(); ++i) {
    const bool real = v[i].imag() == 0.0;
    if ((which == Which::real && !real) || (which == Which::complex && real)) continue;
    if (best == v.size() || std::abs(v[i] - to) < std::abs(v[best] - to)) best = i;
  }
  return best;
}

// The "worst" root: closest to the unit circle (first on ties), optionally among real ones.
std::size_t worst(const std::vector<cd>& v, bool real_only) {
  std::size_t best = v.size();
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (real_only && v[i].imag() != 0.0) continue;
    if (best == v.size() || std::abs(1.0 - std::abs(v[i])) < std::abs(1.0 - std::abs(v[best]))) best = i;
  }
  return best;
}

cd take(std::vector<cd>& v, std::size_t i) {
  if (i >= v.size()) throw NumericalError("zpk_to_sos: cannot pair the zeros with the poles");
  const cd x = v[i];
  v.erase(v.begin() + static_cast<std::ptrdiff_t>(i));
  return x;
}

long count_real(const std::vector<cd>& v) {
  return std::count_if(v.begin(), v.end(), [](cd x) { return x.imag() == 0.0; });
}

// Monic quadratic (1, c1, c2) with roots r1, r2 (a conjugate pair or two reals).
std::pair<double, double> quadratic(cd r1, cd r2) { return {-(r1 + r2).real(), (r1 * r2).real()}; }

// scipy.signal.zpk2sos(z, p, k, pairing='nearest') for a digital filter. Sections are filled
// from the last to the first, each time with the remaining pole closest to the unit circle and
// the zeros nearest to it: the sharpest poles get their own zeros first, which keeps every
// section's gain moderate (pairing the other way round, the low-edge poles of a band-pass end
// up over zeros at z = −1 and the intermediate signal can grow by orders of magnitude). An
// odd order is padded with a pole and a zero at 0, so its first-order section has
// b2 = a2 = 0 (which sosfiltfilt's padding rule counts). The gain goes into the first section.
Sos zpk_to_sos(Zpk f) {
  if (f.z.size() != f.p.size())
    throw NumericalError("zpk_to_sos: digital filter needs as many zeros as poles");
  if (f.p.empty()) throw NumericalError("zpk_to_sos: no poles");
  const std::size_t n_sections = (f.p.size() + 1) / 2;
  if (f.p.size() % 2 == 1) f.p.emplace_back(0.0), f.z.emplace_back(0.0);
  std::vector<cd> z = one_of_each_pair(f.z), p = one_of_each_pair(f.p);

  Sos sos(n_sections);
  for (std::size_t si = n_sections; si-- > 0;) {
    const cd p1 = take(p, worst(p, false));
    const bool p1_real = p1.imag() == 0.0;
    Biquad& s = sos[si];
    cd z1, z2, p2;
    bool single_zero = false, no_zero = false;
    if (p1_real && count_real(p) == 0) {
      // The last real pole: a first-order section (with the padding pole and zero at 0).
      z1 = take(z, nearest(z, p1, Which::real));
      z2 = 0.0, p2 = 0.0;
    } else if (p.size() + 1 == z.size() && !p1_real && count_real(p) == 1 && count_real(z) == 1) {
      // One real pole and one real zero will be left to pair up: this pole takes complex zeros.
      z1 = take(z, nearest(z, p1, Which::complex));
      z2 = std::conj(z1), p2 = std::conj(p1);
    } else {
      p2 = p1_real ? take(p, worst(p, true)) : std::conj(p1);
      if (z.empty()) {
        no_zero = true;
      } else {
        z1 = take(z, nearest(z, p1, Which::any));
        if (z1.imag() != 0.0) z2 = std::conj(z1);
        else if (!z.empty()) z2 = take(z, nearest(z, p1, Which::real));
        else single_zero = true;
      }
    }
    if (no_zero) {
      s.b0 = 0.0, s.b1 = 0.0, s.b2 = 1.0;
    } else if (single_zero) {
      s.b0 = 0.0, s.b1 = 1.0, s.b2 = -z1.real();
    } else {
      s.b0 = 1.0;
      std::tie(s.b1, s.b2) = quadratic(z1, z2);
    }
    std::tie(s.a1, s.a2) = quadratic(p1, p2);
  }
  sos.front().b0 *= f.k, sos.front().b1 *= f.k, sos.front().b2 *= f.k;
  return sos;
}

// A sampling rate must be a positive finite number (an infinite rate would warp every edge to 0).
void check_rate(double srate_hz) {
  if (!(srate_hz > 0.0 && std::isfinite(srate_hz)))
    throw InvalidArgument("srate_hz", detail::to_text(srate_hz), "a finite rate > 0 Hz");
}

void check_edge(const char* name, double f_hz, double srate_hz) {
  if (!(f_hz > 0.0 && f_hz < srate_hz / 2.0))
    throw InvalidArgument(name, detail::to_text(f_hz) + " Hz",
                          "0 < f < Nyquist = " + detail::to_text(srate_hz / 2.0) + " Hz");
}

void check_sos(const Sos& sos) {
  if (sos.empty()) throw InvalidArgument("sos", "0 sections", "at least one section");
  for (std::size_t k = 0; k < sos.size(); ++k) {
    const Biquad& s = sos[k];
    if (!(std::isfinite(s.b0) && std::isfinite(s.b1) && std::isfinite(s.b2) && std::isfinite(s.a1) &&
          std::isfinite(s.a2)))
      throw InvalidArgument("sos", "non-finite coefficient in section " + std::to_string(k), "finite coefficients");
  }
}

template <class Derived> void check_finite(const char* name, const Eigen::DenseBase<Derived>& x) {
  if (!x.allFinite()) throw InvalidArgument(name, "non-finite samples (NaN or inf)", "finite samples");
}

}  // namespace

Sos butterworth(int order, BandType type, double srate_hz, double f1_hz, double f2_hz) {
  require_within("order", order, 1, 32);
  check_rate(srate_hz);
  check_edge("f1_hz", f1_hz, srate_hz);
  const bool band = type == BandType::bandpass || type == BandType::bandstop;
  if (band) {
    check_edge("f2_hz", f2_hz, srate_hz);
    if (!(f2_hz > f1_hz))
      throw InvalidArgument("f2_hz", detail::to_text(f2_hz) + " Hz", "> f1_hz = " + detail::to_text(f1_hz) + " Hz");
  }
  // Normalise to fs = 2 and pre-warp, exactly as scipy.signal.iirfilter does.
  const double fs = 2.0;
  auto warp = [&](double f_hz) { return 2.0 * fs * std::tan(kPi * (2.0 * f_hz / srate_hz) / fs); };
  Zpk proto = butter_prototype(order), analog;
  switch (type) {
    case BandType::lowpass: analog = lp2lp(proto, warp(f1_hz)); break;
    case BandType::highpass: analog = lp2hp(proto, warp(f1_hz)); break;
    case BandType::bandpass:
    case BandType::bandstop: {
      const double w1 = warp(f1_hz), w2 = warp(f2_hz);
      const double bw = w2 - w1, wo = std::sqrt(w1 * w2);
      analog = type == BandType::bandpass ? lp2bp(proto, wo, bw) : lp2bs(proto, wo, bw);
      break;
    }
  }
  return zpk_to_sos(bilinear(analog, fs));
}

Sos iir_notch(double f0_hz, double q, double srate_hz) {
  check_rate(srate_hz);
  check_edge("f0_hz", f0_hz, srate_hz);
  if (!(q > 0.0 && std::isfinite(q))) throw InvalidArgument("q", detail::to_text(q), "a finite quality factor > 0");
  const double w0 = 2.0 * f0_hz / srate_hz;
  const double bw = w0 / q * kPi;
  const double gb = 1.0 / std::sqrt(2.0);
  const double beta = (std::sqrt(1.0 - gb * gb) / gb) * std::tan(bw / 2.0);
  const double gain = 1.0 / (1.0 + beta);
  const double c = std::cos(w0 * kPi);
  Biquad s;
  s.b0 = gain, s.b1 = -2.0 * c * gain, s.b2 = gain;
  s.a1 = -2.0 * gain * c, s.a2 = 2.0 * gain - 1.0;
  return {s};
}

Sos cascade(Sos a, const Sos& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

std::complex<double> frequency_response(const Sos& sos, double f_hz, double srate_hz) {
  check_sos(sos);
  check_rate(srate_hz);
  if (!std::isfinite(f_hz)) throw InvalidArgument("f_hz", detail::to_text(f_hz), "a finite frequency");
  const cd zi = std::exp(cd(0.0, -2.0 * kPi * f_hz / srate_hz));  // z^-1
  cd h = 1.0;
  for (const Biquad& s : sos)
    h *= (s.b0 + zi * (s.b1 + zi * s.b2)) / (1.0 + zi * (s.a1 + zi * s.a2));
  return h;
}

namespace {
// Direct form II transposed over all channels; z: (n_channels, 2 × n_sections).
void run_sections(const Sos& sos, Eigen::MatrixXd& z, const Eigen::MatrixXd& in, Eigen::MatrixXd& out) {
  out = in;
  kernels::run_sections(sos, z.data(), out.data(), in.rows(), in.cols(), in.rows());
}

// Initial state for each channel: zi · x0 (steady state of a constant input x0).
Eigen::MatrixXd initial_state(const Eigen::MatrixX2d& zi, const Eigen::VectorXd& x0) {
  Eigen::MatrixXd z(x0.size(), 2 * zi.rows());
  for (Eigen::Index k = 0; k < zi.rows(); ++k) {
    z.col(2 * k) = zi(k, 0) * x0;
    z.col(2 * k + 1) = zi(k, 1) * x0;
  }
  return z;
}
}  // namespace

Eigen::MatrixXd sosfilt(const Sos& sos, const Eigen::MatrixXd& x) {
  check_sos(sos);
  check_finite("x", x);
  Eigen::MatrixXd z = Eigen::MatrixXd::Zero(x.rows(), 2 * static_cast<Eigen::Index>(sos.size()));
  Eigen::MatrixXd y;
  run_sections(sos, z, x, y);
  return y;
}

Eigen::MatrixX2d sosfilt_zi(const Sos& sos) {
  check_sos(sos);
  Eigen::MatrixX2d zi(sos.size(), 2);
  double scale = 1.0;
  for (std::size_t k = 0; k < sos.size(); ++k) {
    const Biquad& s = sos[k];
    const double asum = 1.0 + s.a1 + s.a2;
    if (std::abs(asum) < 1e-300) throw NumericalError("sosfilt_zi: section has a pole at z = 1");
    const double h = (s.b0 + s.b1 + s.b2) / asum;  // DC gain of this section
    zi(static_cast<Eigen::Index>(k), 0) = scale * (s.b1 + s.b2 - (s.a1 + s.a2) * h);
    zi(static_cast<Eigen::Index>(k), 1) = scale * (s.b2 - s.a2 * h);
    scale *= h;
  }
  return zi;
}

int default_padlen(const Sos& sos) {
  check_sos(sos);
  int b2_zero = 0, a2_zero = 0;
  for (const Biquad& s : sos) b2_zero += s.b2 == 0.0, a2_zero += s.a2 == 0.0;
  const int ntaps = 2 * static_cast<int>(sos.size()) + 1 - std::min(b2_zero, a2_zero);
  return 3 * ntaps;
}

int sosfiltfilt_padded(const Sos& sos, const Eigen::MatrixXd& x, Eigen::MatrixXd& ext, int padlen) {
  check_sos(sos);
  check_finite("x", x);
  const Eigen::Index n = x.cols();
  const int edge = padlen < 0 ? default_padlen(sos) : padlen;
  if (n <= edge)
    throw InvalidArgument("x.n_samples", std::to_string(n),
                          "> padlen = " + std::to_string(edge) + " (the filter's edge padding)");
  // Odd extension: 2·x[0] − x[edge..1] | x | 2·x[-1] − x[-2..-edge-1]. resize() keeps the
  // storage when the shape is unchanged, so a caller looping over equal trials allocates once.
  ext.resize(x.rows(), n + 2 * edge);
  for (int i = 0; i < edge; ++i) {
    ext.col(i) = 2.0 * x.col(0) - x.col(edge - i);
    ext.col(edge + n + i) = 2.0 * x.col(n - 1) - x.col(n - 2 - i);
  }
  ext.middleCols(edge, n) = x;
  // Forward, then backward, both in place (no reversed copies: the backward pass walks the
  // columns from the last one).
  const Eigen::MatrixX2d zi = sosfilt_zi(sos);
  const Eigen::Index nc = ext.rows(), m = ext.cols();
  Eigen::MatrixXd z = initial_state(zi, ext.col(0));
  kernels::run_sections(sos, z.data(), ext.data(), nc, m, nc);
  z = initial_state(zi, ext.col(m - 1));
  kernels::run_sections(sos, z.data(), ext.data() + (m - 1) * nc, nc, m, -nc);
  return edge;
}

Eigen::MatrixXd sosfiltfilt(const Sos& sos, const Eigen::MatrixXd& x, int padlen) {
  Eigen::MatrixXd ext;
  const int edge = sosfiltfilt_padded(sos, x, ext, padlen);
  return ext.middleCols(edge, x.cols());
}

StreamingFilter::StreamingFilter(Sos sos, int n_channels) : sos_(std::move(sos)), n_channels_(n_channels) {
  check_sos(sos_);
  require_within("n_channels", n_channels, 1, 4096);
  reset();
}

void StreamingFilter::reset() { z_ = Eigen::MatrixXd::Zero(n_channels_, 2 * static_cast<Eigen::Index>(sos_.size())); }

void StreamingFilter::prime(const Eigen::VectorXd& first) {
  if (first.size() != n_channels_)
    throw InvalidArgument("first.size", std::to_string(first.size()), "n_channels = " + std::to_string(n_channels_));
  check_finite("first", first);
  z_ = initial_state(sosfilt_zi(sos_), first);
}

void StreamingFilter::process(const Eigen::MatrixXd& in, Eigen::MatrixXd& out) {
  if (in.rows() != n_channels_)
    throw InvalidArgument("chunk.n_channels", std::to_string(in.rows()), std::to_string(n_channels_));
  // A NaN would stay in the carried state and poison every later chunk: refuse it up front.
  check_finite("chunk", in);
  run_sections(sos_, z_, in, out);
}

Eigen::MatrixXd StreamingFilter::process(const Eigen::MatrixXd& in) {
  Eigen::MatrixXd out;
  process(in, out);
  return out;
}

}  // namespace reach::core
