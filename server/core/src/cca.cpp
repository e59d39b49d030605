#include "reach/core/cca.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "reach/core/errors.hpp"
#include "kernels.hpp"

namespace reach::core {
namespace {

void check_common(const char* name, const Eigen::MatrixXd& a) {
  if (a.rows() < 1 || a.cols() < 2)
    throw InvalidArgument(name, std::to_string(a.rows()) + " x " + std::to_string(a.cols()),
                          "at least 1 variable and 2 samples");
  if (!a.allFinite()) throw InvalidArgument(name, "non-finite values (NaN or inf)", "finite samples");
}

// Relative tolerance on |R_ii| below which a column is taken as dependent.
constexpr double kRankTol = 1e-10;

// det(T − x·I) of the tridiagonal T (diagonal a, off-diagonal b) and its first two
// derivatives in x, by the three-term recurrence.
void char_poly(const double* a, const double* b2, int n, double x, double& f, double& df, double& d2f) {
  double p0 = 1.0, p1 = a[0] - x;  // p_{i-2}, p_{i-1}
  double q0 = 0.0, q1 = -1.0;      // p'
  double r0 = 0.0, r1 = 0.0;       // p''
  for (int i = 1; i < n; ++i) {
    const double ax = a[i] - x;
    const double p2 = ax * p1 - b2[i - 1] * p0;
    const double q2 = ax * q1 - p1 - b2[i - 1] * q0;
    const double r2 = ax * r1 - 2.0 * q1 - b2[i - 1] * r0;
    p0 = p1, p1 = p2, q0 = q1, q1 = q2, r0 = r1, r1 = r2;
  }
  f = p1, df = q1, d2f = r1;
}

}  // namespace

Eigen::MatrixXd cca_reference(double f_hz, int n_harmonics, int n_samples, double srate_hz, long start_sample,
                              bool allow_aliasing) {
  if (!(srate_hz > 0.0 && std::isfinite(srate_hz)))
    throw InvalidArgument("srate_hz", detail::to_text(srate_hz), "a finite rate > 0 Hz");
  require_positive("f_hz", f_hz);
  require_within("n_harmonics", n_harmonics, 1, 64);
  require_within("n_samples", n_samples, 2, 1 << 24);
  if (!allow_aliasing && !(n_harmonics * f_hz < srate_hz / 2.0))
    throw InvalidArgument("n_harmonics * f_hz", detail::to_text(n_harmonics * f_hz) + " Hz",
                          "< Nyquist = " + detail::to_text(srate_hz / 2.0) + " Hz (fewer harmonics or a higher rate)");
  Eigen::MatrixXd y(2 * n_harmonics, n_samples);
  for (int h = 1; h <= n_harmonics; ++h) {
    const double w = 2.0 * std::numbers::pi * h * f_hz / srate_hz;
    for (int n = 0; n < n_samples; ++n) {
      const double arg = w * static_cast<double>(start_sample + n);
      y(2 * (h - 1), n) = std::sin(arg);
      y(2 * (h - 1) + 1, n) = std::cos(arg);
    }
  }
  return y;
}

double largest_eigenvalue(const Eigen::Ref<const Eigen::MatrixXd>& a) {
  const auto n = static_cast<int>(a.rows());
  if (n != a.cols() || n < 1) throw InvalidArgument("a", std::to_string(a.rows()) + " x " + std::to_string(a.cols()), "a square matrix");
  if (n == 1) return a(0, 0);
  // Householder tridiagonalisation of the lower triangle (in a copy), then Laguerre's method
  // on the characteristic polynomial from an upper bound: for a polynomial with only real
  // roots it decreases monotonically to the largest root, cubically once near it.
  // Plain loops on a stack copy: at n ≈ 10 Eigen's dynamic-size expressions cost more than
  // the arithmetic. t is (n, n) column-major, kept symmetric in its trailing block.
  std::vector<double> heap;
  double stack[16 * 16 + 2 * 16];
  double* t = stack;
  if (n > 16) heap.resize(static_cast<std::size_t>(n * n + 2 * n)), t = heap.data();
  double* v = t + n * n;
  double* w = v + n;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) t[i + j * n] = i >= j ? a(i, j) : a(j, i);
  for (int k = 0; k + 2 < n; ++k) {
    const int m = n - k - 1, o = k + 1;  // the trailing block starts at row/column o
    double alpha2 = 0.0;
    for (int i = 0; i < m; ++i) alpha2 += t[(o + i) + k * n] * t[(o + i) + k * n];
    if (alpha2 == 0.0) continue;
    const double x0 = t[o + k * n];
    const double beta = x0 >= 0.0 ? -std::sqrt(alpha2) : std::sqrt(alpha2);
    for (int i = 0; i < m; ++i) v[i] = t[(o + i) + k * n];
    v[0] -= beta;
    double vv = 0.0;
    for (int i = 0; i < m; ++i) vv += v[i] * v[i];
    if (vv == 0.0) continue;
    // A ← H A H, H = I − 2 v vᵀ / vᵀv: A − v wᵀ − w vᵀ with w = (2/vv)·A v − ((2/vv)·vᵀ A v / vv)·v.
    double vw = 0.0;
    for (int i = 0; i < m; ++i) {
      double s = 0.0;
      for (int j = 0; j < m; ++j) s += t[(o + i) + (o + j) * n] * v[j];
      w[i] = (2.0 / vv) * s;
      vw += v[i] * w[i];
    }
    for (int i = 0; i < m; ++i) w[i] -= (vw / vv) * v[i];
    for (int j = 0; j < m; ++j)
      for (int i = 0; i < m; ++i) t[(o + i) + (o + j) * n] -= v[i] * w[j] + w[i] * v[j];
    t[o + k * n] = beta;  // the new sub-diagonal entry; the rest of column k is not read again
  }
  double diag[64], off2[64];
  const bool small = n <= 64;
  Eigen::VectorXd dv, ov;
  double *da = diag, *ob = off2;
  if (!small) dv.resize(n), ov.resize(n), da = dv.data(), ob = ov.data();
  double bound = -std::numeric_limits<double>::infinity(), max_diag = 0.0;
  for (int i = 0; i < n; ++i) {
    da[i] = t[i + i * n];
    const double sub = i + 1 < n ? t[(i + 1) + i * n] : 0.0;
    const double left = i > 0 ? std::abs(t[i + (i - 1) * n]) : 0.0, right = std::abs(sub);
    if (i + 1 < n) ob[i] = sub * sub;
    bound = std::max(bound, da[i] + left + right);  // Gershgorin: no eigenvalue above this
    max_diag = std::max(max_diag, std::abs(da[i]));
  }
  const double scale = std::max(std::abs(bound), max_diag);
  if (scale == 0.0) return 0.0;
  double x = bound + 1e-12 * scale;
  for (int it = 0; it < 100; ++it) {
    double f, df, d2f;
    char_poly(da, ob, n, x, f, df, d2f);
    if (f == 0.0) return x;
    const double g = df / f, h = g * g - d2f / f;
    const double disc = std::sqrt(std::max(0.0, (n - 1) * (n * h - g * g)));
    const double denom = g + (g >= 0.0 ? disc : -disc);
    if (denom == 0.0) break;
    const double step = n / denom;
    const double next = x - step;
    if (!(next < x)) return x;  // converged: rounding stops the monotone descent
    x = next;
    if (std::abs(step) <= 4.0 * std::numeric_limits<double>::epsilon() * scale) return x;
  }
  // Not converged (an exactly repeated top eigenvalue converges only linearly): the full solver.
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(a, Eigen::EigenvaluesOnly);
  return eig.eigenvalues()(n - 1);
}

Eigen::MatrixXd centred_orthonormal_basis(const Eigen::MatrixXd& a) {
  check_common("a", a);
  const Eigen::MatrixXd ac = (a.colwise() - a.rowwise().mean()).transpose();  // (n_samples, vars)
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(ac);
  const double scale = qr.maxPivot();
  if (scale == 0.0) return Eigen::MatrixXd(ac.rows(), 0);
  qr.setThreshold(kRankTol);
  const Eigen::Index rank = qr.rank();
  return qr.householderQ() * Eigen::MatrixXd::Identity(ac.rows(), rank);
}

Eigen::VectorXd canonical_correlations(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y) {
  check_common("x", x);
  check_common("y", y);
  if (x.cols() != y.cols())
    throw InvalidArgument("y.n_samples", std::to_string(y.cols()), "x.n_samples = " + std::to_string(x.cols()));
  const Eigen::MatrixXd qx = centred_orthonormal_basis(x), qy = centred_orthonormal_basis(y);
  if (qx.cols() == 0 || qy.cols() == 0) return Eigen::VectorXd::Zero(0);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(qx.transpose() * qy);
  // Rounding can push a perfect correlation a hair above 1.
  return svd.singularValues().cwiseMin(1.0);
}

double cca_correlation(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y) {
  const Eigen::VectorXd r = canonical_correlations(x, y);
  return r.size() ? r(0) : 0.0;
}

CcaReferenceSet::CcaReferenceSet(std::vector<double> frequencies_hz, int n_harmonics, int n_samples, double srate_hz,
                                 bool allow_aliasing)
    : frequencies_hz_(std::move(frequencies_hz)), n_harmonics_(n_harmonics), n_samples_(n_samples), srate_hz_(srate_hz) {
  if (frequencies_hz_.empty()) throw InvalidArgument("frequencies_hz", "empty", "at least one frequency");
  require_within("n_harmonics", n_harmonics, 1, 64);  // before 2·n_harmonics + 2 is formed
  require_within("n_samples", n_samples, 2 * n_harmonics + 2, 1 << 24);
  const int m = 2 * n_harmonics;
  const auto nf = static_cast<Eigen::Index>(frequencies_hz_.size());
  q_all_.resize(n_samples, nf * m);
  fundamental_.resize(2 * nf, n_samples);
  for (Eigen::Index i = 0; i < nf; ++i) {
    const Eigen::MatrixXd y =
        cca_reference(frequencies_hz_[static_cast<std::size_t>(i)], n_harmonics, n_samples, srate_hz, 0, allow_aliasing);
    const Eigen::MatrixXd qy = centred_orthonormal_basis(y);
    if (qy.cols() != m)
      throw InvalidArgument("n_samples", std::to_string(n_samples),
                            "a window long enough for independent references at " +
                                detail::to_text(frequencies_hz_[static_cast<std::size_t>(i)]) + " Hz");
    q_all_.middleCols(i * m, m) = qy;
    fundamental_.middleRows(2 * i, 2) = y.topRows(2);
  }
  q_col_sums_ = q_all_.colwise().sum();

  // The sums path: block references, the window's reference sums and R_i⁻¹ of the QR of
  // each centred window reference (its orthonormal basis is Y_cᵀ R_i⁻¹).
  block_refs_.resize(nf * m, kBlockSamples);
  window_ref_sums_.resize(nf * m);
  ref_whiten_.resize(m, nf * m);
  for (Eigen::Index i = 0; i < nf; ++i) {
    const double f = frequencies_hz_[static_cast<std::size_t>(i)];
    cycles_per_sample_.push_back(f / srate_hz);
    block_refs_.middleRows(i * m, m) = cca_reference(f, n_harmonics, kBlockSamples, srate_hz, 0, allow_aliasing);
    const Eigen::MatrixXd y = cca_reference(f, n_harmonics, n_samples, srate_hz, 0, allow_aliasing);
    window_ref_sums_.segment(i * m, m) = y.rowwise().sum();
    const Eigen::MatrixXd yc = (y.colwise() - y.rowwise().mean()).transpose();  // (n_samples, m)
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(yc);
    const Eigen::MatrixXd r = qr.matrixQR().topRows(m).triangularView<Eigen::Upper>();
    ref_whiten_.middleCols(i * m, m) = r.triangularView<Eigen::Upper>().solve(Eigen::MatrixXd::Identity(m, m));
  }
}

void CcaSums::reset(Eigen::Index n_channels, Eigen::Index n_refs) {
  xy.setZero(n_channels, n_refs);
  xx.setZero(n_channels, n_channels);
  x.setZero(n_channels);
  n = 0;
}

CcaSums& CcaSums::operator+=(const CcaSums& other) {
  xy += other.xy;
  xx += other.xx;
  x += other.x;
  n += other.n;
  return *this;
}

void CcaReferenceSet::phases(long t, Eigen::VectorXd& c, Eigen::VectorXd& s) const {
  const auto nf = static_cast<Eigen::Index>(frequencies_hz_.size());
  c.resize(nf * n_harmonics_);
  s.resize(nf * n_harmonics_);
  for (Eigen::Index i = 0; i < nf; ++i) {
    // The fractional cycle first: 2π·f·t/srate itself grows without bound over a session.
    const double cyc = cycles_per_sample_[static_cast<std::size_t>(i)] * static_cast<double>(t);
    const double theta = 2.0 * std::numbers::pi * (cyc - std::floor(cyc));
    const double c1 = std::cos(theta), s1 = std::sin(theta);
    double ch = c1, sh = s1;
    for (int h = 0; h < n_harmonics_; ++h) {
      c(i * n_harmonics_ + h) = ch;
      s(i * n_harmonics_ + h) = sh;
      const double cn = ch * c1 - sh * s1;  // angle addition: (h+1)·θ from h·θ and θ
      sh = sh * c1 + ch * s1;
      ch = cn;
    }
  }
}

void CcaReferenceSet::accumulate(const Eigen::Ref<const Eigen::MatrixXd>& x, long start_sample, CcaSums& sums) const {
  const Eigen::Index p = x.rows(), nref = q_all_.cols();
  if (sums.xy.size() == 0) sums.reset(p, nref);
  if (sums.xy.rows() != p || sums.xy.cols() != nref)
    throw InvalidArgument("sums", std::to_string(sums.xy.rows()) + " channels x " + std::to_string(sums.xy.cols()) + " references",
                          std::to_string(p) + " x " + std::to_string(nref));
  if (x.cols() > 0 && x.outerStride() != p) {  // the kernel wants packed columns
    const Eigen::MatrixXd packed = x;
    accumulate(packed, start_sample, sums);
    return;
  }
  Eigen::MatrixXd prod(nref, p), gram(p, p);  // prod(j, c) = Σ_τ x(c, τ) y_j(τ), this block's frame
  Eigen::VectorXd c, s;
  for (Eigen::Index off = 0; off < x.cols(); off += kBlockSamples) {
    const Eigen::Index len = std::min<Eigen::Index>(kBlockSamples, x.cols() - off);
    const double* xb = x.data() + off * p;
    kernels::block_product(xb, p, block_refs_.data(), nref, len, prod.data());
    kernels::gram(xb, p, len, gram.data());
    // Rotate each sin/cos pair to absolute time: y(t0 + τ) = R(θ0) y(τ), so Σ x yᵀ gains R(θ0)ᵀ.
    phases(start_sample + static_cast<long>(off), c, s);
    for (Eigen::Index k = 0; k < c.size(); ++k) {
      const Eigen::Index js = 2 * k, jc = 2 * k + 1;  // k = i·n_harmonics + h − 1
      sums.xy.col(js) += c(k) * prod.row(js).transpose() + s(k) * prod.row(jc).transpose();
      sums.xy.col(jc) += c(k) * prod.row(jc).transpose() - s(k) * prod.row(js).transpose();
    }
    sums.xx += gram;
    sums.x += x.middleCols(off, len).rowwise().sum();
    sums.n += static_cast<long>(len);
  }
}

std::optional<Eigen::VectorXd> CcaReferenceSet::correlations(const CcaSums& sums, long start_sample) const {
  const auto nf = static_cast<Eigen::Index>(frequencies_hz_.size());
  const Eigen::Index m = 2 * n_harmonics_, p = sums.xy.rows();
  if (sums.n != n_samples_)
    throw InvalidArgument("sums.n", std::to_string(sums.n), "the reference length " + std::to_string(n_samples_));
  if (sums.xy.cols() != nf * m || sums.xx.rows() != p || sums.x.size() != p)
    throw InvalidArgument("sums", "a shape of " + std::to_string(p) + " x " + std::to_string(sums.xy.cols()),
                          std::to_string(nf * m) + " references");
  if (p > n_samples_) return std::nullopt;
  // Back to the window's own time frame: Σ x y_wᵀ = (Σ x y_absᵀ) R(θ_start).
  Eigen::VectorXd c, s;
  phases(start_sample, c, s);
  Eigen::MatrixXd b(p, nf * m);
  for (Eigen::Index k = 0; k < c.size(); ++k) {
    const Eigen::Index js = 2 * k, jc = 2 * k + 1;
    b.col(js) = c(k) * sums.xy.col(js) - s(k) * sums.xy.col(jc);
    b.col(jc) = s(k) * sums.xy.col(js) + c(k) * sums.xy.col(jc);
  }
  const double inv_n = 1.0 / static_cast<double>(n_samples_);
  b.noalias() -= (inv_n * sums.x) * window_ref_sums_.transpose();  // X_c Y_cᵀ = X Yᵀ − n x̄ ȳᵀ
  Eigen::MatrixXd cxx = sums.xx;
  cxx.noalias() -= (inv_n * sums.x) * sums.x.transpose();
  Eigen::LLT<Eigen::MatrixXd, Eigen::Lower> llt(cxx);
  if (llt.info() != Eigen::Success) return std::nullopt;
  const auto d = llt.matrixLLT().diagonal();
  // diag L = |diag R| of the window's QR: the same rank test as the QR path, but tighter.
  if (!(d.minCoeff() > 1e-4 * d.maxCoeff())) return std::nullopt;
  llt.matrixL().solveInPlace(b);  // L⁻¹ X_c Y_cᵀ
  Eigen::VectorXd rho(nf);
  Eigen::MatrixXd mi(p, m), gram(p, p);
  for (Eigen::Index i = 0; i < nf; ++i) {
    // Coefficient-wise products: at these sizes (9 × 10) GEMM's packing costs more than it saves.
    mi.noalias() = b.middleCols(i * m, m).lazyProduct(ref_whiten_.middleCols(i * m, m));
    gram.noalias() = mi.lazyProduct(mi.transpose());
    rho(i) = std::min(1.0, std::sqrt(std::max(0.0, largest_eigenvalue(gram))));
  }
  return rho;
}

double CcaReferenceSet::mean_psd(const CcaSums& sums, int frequency_index) const {
  require_within("frequency_index", frequency_index, 0, static_cast<int>(frequencies_hz_.size()) - 1);
  if (sums.n < 1) throw InvalidArgument("sums.n", std::to_string(sums.n), ">= 1 sample");
  // |Σ x sin|² + |Σ x cos|² of the fundamental does not depend on the time frame.
  const Eigen::Index j = frequency_index * 2 * n_harmonics_;
  const double power = sums.xy.col(j).squaredNorm() + sums.xy.col(j + 1).squaredNorm();
  return 2.0 * power / (srate_hz_ * static_cast<double>(sums.n)) / static_cast<double>(sums.xy.rows());
}

Eigen::VectorXd CcaReferenceSet::correlations(const Eigen::MatrixXd& x) const {
  check_common("x", x);
  if (x.cols() != n_samples_)
    throw InvalidArgument("x.n_samples", std::to_string(x.cols()), "the reference length " + std::to_string(n_samples_));
  const auto nf = static_cast<Eigen::Index>(frequencies_hz_.size());
  const Eigen::Index w = 2 * n_harmonics_;
  Eigen::VectorXd rho = Eigen::VectorXd::Zero(nf);
  // Q_xᵀ Q_y = R_x⁻ᵀ X_cᵀ Q_y: only the R of the window's QR is needed, never Q_x. The
  // stored bases have zero-mean columns, so X_c Q_y = X Q_y − x̄ (1ᵀ Q_y), with 1ᵀ Q_y kept
  // to cancel its rounding. ρ_i² is the largest eigenvalue of the small M_i M_iᵀ.
  Eigen::MatrixXd xc = (x.colwise() - x.rowwise().mean()).transpose();  // (n_samples, n_channels)
  Eigen::HouseholderQR<Eigen::Ref<Eigen::MatrixXd>> qr(xc);
  const Eigen::Index p = x.rows();
  const auto diag = qr.matrixQR().diagonal().cwiseAbs();
  if (p > n_samples_ || !(diag.maxCoeff() > 0.0 && diag.minCoeff() > kRankTol * diag.maxCoeff())) {
    // Rank-deficient window (a flat or duplicated channel): the pivoted basis of its rank.
    const Eigen::MatrixXd qx = centred_orthonormal_basis(x);
    if (qx.cols() == 0) return rho;
    const Eigen::MatrixXd m = qx.transpose() * q_all_;  // (rank, n_freq · 2·n_harmonics)
    for (Eigen::Index i = 0; i < nf; ++i) {
      Eigen::JacobiSVD<Eigen::MatrixXd> svd(m.middleCols(i * w, w));
      rho(i) = std::min(1.0, svd.singularValues()(0));
    }
    return rho;
  }
  Eigen::MatrixXd c = x * q_all_;                      // (n_channels, n_freq · 2·n_harmonics)
  c.noalias() -= x.rowwise().mean() * q_col_sums_;
  qr.matrixQR().topLeftCorner(p, p).triangularView<Eigen::Upper>().transpose().solveInPlace(c);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(p);
  for (Eigen::Index i = 0; i < nf; ++i) {
    const auto mi = c.middleCols(i * w, w);
    eig.compute(mi * mi.transpose(), Eigen::EigenvaluesOnly);
    rho(i) = std::min(1.0, std::sqrt(std::max(0.0, eig.eigenvalues()(p - 1))));
  }
  return rho;
}

double CcaReferenceSet::mean_psd(const Eigen::MatrixXd& x, int frequency_index) const {
  require_within("frequency_index", frequency_index, 0, static_cast<int>(frequencies_hz_.size()) - 1);
  check_common("x", x);
  if (x.cols() != n_samples_)
    throw InvalidArgument("x.n_samples", std::to_string(x.cols()), "the reference length " + std::to_string(n_samples_));
  const Eigen::VectorXd s = x * fundamental_.row(2 * frequency_index).transpose();
  const Eigen::VectorXd c = x * fundamental_.row(2 * frequency_index + 1).transpose();
  return 2.0 * (s.squaredNorm() + c.squaredNorm()) / (srate_hz_ * n_samples_) / static_cast<double>(x.rows());
}

CcaSegmentSums::CcaSegmentSums(const CcaReferenceSet& refs, const Eigen::MatrixXd& x, Eigen::Index origin)
    : refs_(refs), x_(x), origin_(origin) {
  if (origin < 0 || origin > x.cols())
    throw InvalidArgument("origin", std::to_string(origin), "0.." + std::to_string(x.cols()));
  constexpr Eigen::Index b = CcaReferenceSet::kBlockSamples;
  for (Eigen::Index from = origin; from + b <= x.cols(); from += b) {
    CcaSums sums;
    refs_.accumulate(x.middleCols(from, b), static_cast<long>(from), sums);
    blocks_.push_back(std::move(sums));
  }
}

CcaSums CcaSegmentSums::window(Eigen::Index start, Eigen::Index n) const {
  if (start < 0 || n < 1 || start + n > x_.cols())
    throw InvalidArgument("window", "samples " + std::to_string(start) + ".." + std::to_string(start + n),
                          "inside the segment's 0.." + std::to_string(x_.cols()));
  constexpr Eigen::Index b = CcaReferenceSet::kBlockSamples;
  const Eigen::Index end = start + n;
  // Whole blocks k with origin + k·b >= start and origin + (k+1)·b <= end.
  const Eigen::Index rel = start - origin_;
  Eigen::Index k0 = rel <= 0 ? 0 : (rel + b - 1) / b;
  Eigen::Index k1 = end < origin_ ? 0 : std::min<Eigen::Index>((end - origin_) / b, static_cast<Eigen::Index>(blocks_.size()));
  CcaSums sums;
  sums.reset(x_.rows(), static_cast<Eigen::Index>(refs_.frequencies_hz().size()) * 2 * refs_.n_harmonics());
  if (start < origin_ || k0 >= k1) {
    refs_.accumulate(x_.middleCols(start, n), static_cast<long>(start), sums);
    return sums;
  }
  const Eigen::Index a = origin_ + k0 * b, z = origin_ + k1 * b;
  if (a > start) refs_.accumulate(x_.middleCols(start, a - start), static_cast<long>(start), sums);
  for (Eigen::Index k = k0; k < k1; ++k) sums += blocks_[static_cast<std::size_t>(k)];
  if (end > z) refs_.accumulate(x_.middleCols(z, end - z), static_cast<long>(z), sums);
  return sums;
}

}  // namespace reach::core
