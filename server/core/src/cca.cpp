#include "reach/core/cca.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include <Eigen/QR>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "reach/core/errors.hpp"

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

}  // namespace reach::core
