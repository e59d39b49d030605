#include "reach/core/trca.hpp"

#include <cmath>
#include <string>

#include <Eigen/Eigenvalues>

#include "reach/core/errors.hpp"

namespace reach::core {
namespace {

// Relative tolerance below which an eigenvalue of the trial covariance Q counts as zero
// (a flat or linearly dependent channel), as the rank tolerance of the stable CCA.
constexpr double kRankTol = 1e-10;

Eigen::MatrixXd centred_rows(const Eigen::MatrixXd& x) { return x.colwise() - x.rowwise().mean(); }

// Top generalised eigenvector of S w = λ Q w, normalised so that wᵀ Q w = 1.
// Q (symmetric, positive semi-definite) is whitened through its eigen-decomposition,
// keeping the directions above the rank tolerance, so a flat or duplicated channel leaves a
// well-defined filter instead of the garbage of a Cholesky factor of a singular matrix.
Eigen::VectorXd top_generalised_eigenvector(const Eigen::MatrixXd& s, const Eigen::MatrixXd& q, int cls) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eq(q);
  if (eq.info() != Eigen::Success)
    throw NumericalError("TRCA: the trial covariance of class " + std::to_string(cls) + " did not decompose");
  const Eigen::VectorXd& lam = eq.eigenvalues();  // ascending
  const double lmax = lam(lam.size() - 1);
  if (!(lmax > 0.0) || !std::isfinite(lmax))
    throw NumericalError("TRCA: the trials of class " + std::to_string(cls) + " have no variance (all channels flat)");
  Eigen::Index first = 0;
  while (lam(first) <= kRankTol * lmax) ++first;
  const Eigen::Index rank = lam.size() - first;
  // P: (n_channels, rank) with Pᵀ Q P = I.
  const Eigen::MatrixXd p =
      eq.eigenvectors().rightCols(rank) * lam.tail(rank).cwiseSqrt().cwiseInverse().asDiagonal();
  Eigen::MatrixXd c = p.transpose() * s * p;
  c = 0.5 * (c + c.transpose());
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> ec(c);
  if (ec.info() != Eigen::Success)
    throw NumericalError("TRCA: the eigenproblem of class " + std::to_string(cls) + " did not converge");
  Eigen::VectorXd w = p * ec.eigenvectors().col(rank - 1);  // largest eigenvalue last
  // The sign of an eigenvector is arbitrary: fix it (largest-magnitude weight positive).
  Eigen::Index imax = 0;
  w.cwiseAbs().maxCoeff(&imax);
  if (w(imax) < 0.0) w = -w;
  return w;
}

// Pearson correlation of the rows of `a` (already centred) concatenated with those of `b`
// (already centred, Frobenius norm `b_norm`); 0 when either side is constant.
double centred_correlation(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, double b_norm) {
  const double den = a.norm() * b_norm;
  return den > 0.0 ? a.cwiseProduct(b).sum() / den : 0.0;
}

}  // namespace

TrcaDecoder::TrcaDecoder(TrcaParams params) : params_(params) {
  require_within("n_classes", params_.n_classes, 2, 1024);
}

void TrcaDecoder::fit(const std::vector<Eigen::MatrixXd>& trials, const std::vector<int>& labels) {
  const int nc = check_training_set(trials, labels, params_.n_classes, 2);
  const Eigen::Index ns = trials.front().cols();
  const auto n_cls = static_cast<std::size_t>(params_.n_classes);
  // Built aside and committed at the end, so a failed fit leaves the decoder as it was.
  Eigen::MatrixXd filters(nc, params_.n_classes);
  std::vector<Eigen::MatrixXd> templates(n_cls, Eigen::MatrixXd::Zero(nc, ns));
  for (int k = 0; k < params_.n_classes; ++k) {
    Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(nc, ns);  // Σ X̃_i, X̃_i = X_i with its channel means removed
    Eigen::MatrixXd own = Eigen::MatrixXd::Zero(nc, nc);  // Σ X̃_i X̃_iᵀ
    std::vector<Eigen::VectorXd> means;                   // channel means of each trial
    for (std::size_t i = 0; i < trials.size(); ++i) {
      if (labels[i] != k) continue;
      means.push_back(trials[i].rowwise().mean());
      const Eigen::MatrixXd xc = trials[i].colwise() - means.back();
      sum += xc;
      own.noalias() += xc * xc.transpose();
      templates[static_cast<std::size_t>(k)] += trials[i];
    }
    const auto n = static_cast<double>(means.size());
    templates[static_cast<std::size_t>(k)] /= n;
    // S = Σ_{i≠j} X̃_i X̃_jᵀ = (Σ X̃_i)(Σ X̃_i)ᵀ − Σ X̃_i X̃_iᵀ.
    const Eigen::MatrixXd s = sum * sum.transpose() - own;
    // Q: covariance of the trials concatenated, centred by their common mean (Nakanishi
    // et al.), split into its within-trial and between-trial-mean parts (no cancellation
    // against a large DC offset), per sample, so that wᵀ Q w = 1 gives the filtered
    // training data unit variance whatever the class's trial count.
    Eigen::VectorXd grand = Eigen::VectorXd::Zero(nc);
    for (const auto& m : means) grand += m;
    grand /= n;
    Eigen::MatrixXd q = own;
    for (const auto& m : means) q.noalias() += static_cast<double>(ns) * (m - grand) * (m - grand).transpose();
    q /= n * static_cast<double>(ns) - 1.0;
    filters.col(k) = top_generalised_eigenvector(s, q, k);
  }

  // Projected, centred templates for scoring.
  std::vector<Eigen::MatrixXd> projected(n_cls);
  std::vector<double> norms(n_cls);
  for (std::size_t k = 0; k < n_cls; ++k) {
    const Eigen::MatrixXd y = params_.ensemble ? Eigen::MatrixXd(filters.transpose() * templates[k])
                                               : Eigen::MatrixXd(filters.col(static_cast<Eigen::Index>(k)).transpose() *
                                                                 templates[k]);
    projected[k] = centred_rows(y);
    norms[k] = projected[k].norm();
  }
  filters_ = std::move(filters);
  templates_ = std::move(templates);
  projected_ = std::move(projected);
  projected_norms_ = std::move(norms);
}

Eigen::VectorXd TrcaDecoder::scores(const Eigen::MatrixXd& window) const {
  if (templates_.empty()) throw Error("core.not_fitted", "TRCA: scores() called before fit()");
  if (window.rows() != filters_.rows() || window.cols() != templates_.front().cols())
    throw InvalidArgument("window.shape", std::to_string(window.rows()) + " x " + std::to_string(window.cols()),
                          "the training shape " + std::to_string(filters_.rows()) + " x " +
                              std::to_string(templates_.front().cols()));
  if (!window.allFinite()) throw InvalidArgument("window", "non-finite values (NaN or inf)", "finite samples");
  Eigen::VectorXd r(params_.n_classes);
  if (params_.ensemble) {
    // r_k = corr(vec(WᵀX), vec(WᵀT_k)), every filtered component centred, so the score does
    // not depend on the arbitrary sign of each filter nor on channel offsets.
    const Eigen::MatrixXd a = centred_rows(filters_.transpose() * window);
    for (int k = 0; k < params_.n_classes; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      r(k) = centred_correlation(a, projected_[kk], projected_norms_[kk]);
    }
  } else {
    const Eigen::MatrixXd all = filters_.transpose() * window;  // row k: w_kᵀ X
    for (int k = 0; k < params_.n_classes; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      r(k) = centred_correlation(centred_rows(all.row(k)), projected_[kk], projected_norms_[kk]);
    }
  }
  return r;
}

}  // namespace reach::core
