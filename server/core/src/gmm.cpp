#include "reach/core/gmm.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "reach/core/errors.hpp"

namespace reach::core {

namespace {

struct Components {
  Eigen::VectorXd weights;                   // (K)
  Eigen::MatrixXd means;                     // (K, d)
  std::vector<Eigen::MatrixXd> covariances;  // K × (d, d)
  std::vector<Eigen::MatrixXd> chol;         // K × (d, d), lower
  Eigen::VectorXd half_log_det;              // (K)
};

void factorise_into(Components& c, const char* when) {
  const auto k = static_cast<Eigen::Index>(c.covariances.size());
  c.chol.resize(static_cast<std::size_t>(k));
  c.half_log_det.resize(k);
  for (Eigen::Index j = 0; j < k; ++j) {
    const auto& cov = c.covariances[static_cast<std::size_t>(j)];
    Eigen::LLT<Eigen::MatrixXd> llt(cov);
    if (llt.info() != Eigen::Success || !(llt.matrixL().toDenseMatrix().diagonal().array() > 0.0).all())
      throw NumericalError("degenerate covariance: GMM component " + std::to_string(j) + " is not positive definite (" +
                           when + "); the data of this component are identical or collinear — use fewer components "
                           "or more data");
    c.chol[static_cast<std::size_t>(j)] = llt.matrixL();
    c.half_log_det(j) = c.chol[static_cast<std::size_t>(j)].diagonal().array().log().sum();
  }
}

// log(w_k) + log N(x_i | μ_k, Σ_k): (n, K).
Eigen::MatrixXd weighted_log_prob_of(const Eigen::VectorXd& weights, const Eigen::MatrixXd& means,
                                     const std::vector<Eigen::MatrixXd>& chol, const Eigen::VectorXd& half_log_det,
                                     const Eigen::MatrixXd& x) {
  const Eigen::Index n = x.rows(), d = x.cols(), k = weights.size();
  const double log_2pi_term = 0.5 * static_cast<double>(d) * std::log(2.0 * std::numbers::pi);
  Eigen::MatrixXd out(n, k);
  for (Eigen::Index j = 0; j < k; ++j) {
    const Eigen::MatrixXd& l = chol[static_cast<std::size_t>(j)];
    const double c = std::log(weights(j)) - log_2pi_term - half_log_det(j);
    if (d == 2) {
      // The brightness features are 2-D: the triangular solve in closed form, column-wise.
      const Eigen::ArrayXd y0 = (x.col(0).array() - means(j, 0)) / l(0, 0);
      const Eigen::ArrayXd y1 = (x.col(1).array() - means(j, 1) - l(1, 0) * y0) / l(1, 1);
      out.col(j) = (c - 0.5 * (y0.square() + y1.square())).matrix();
      continue;
    }
    Eigen::MatrixXd diff = (x.rowwise() - means.row(j)).transpose();  // (d, n)
    l.triangularView<Eigen::Lower>().solveInPlace(diff);
    out.col(j) = (c - 0.5 * diff.colwise().squaredNorm().array()).matrix().transpose();
  }
  return out;
}

// Row-wise log Σ_k exp(a_ik): (n). Column sweeps keep the loops contiguous.
Eigen::VectorXd log_sum_exp_rows(const Eigen::MatrixXd& a) {
  Eigen::ArrayXd m = a.col(0).array();
  for (Eigen::Index j = 1; j < a.cols(); ++j) m = m.max(a.col(j).array());
  m = m.isFinite().select(m, 0.0);  // all −inf (or +inf) rows: let exp/log give the limit
  Eigen::ArrayXd sum = Eigen::ArrayXd::Zero(a.rows());
  for (Eigen::Index j = 0; j < a.cols(); ++j) sum += (a.col(j).array() - m).exp();
  return (m + sum.log()).matrix();
}

// E-step on weighted log-probabilities wlp (n, K): responsibilities (n, K) and the mean
// log-likelihood, sharing one pass of exponentials between the two.
double e_step(const Eigen::MatrixXd& wlp, Eigen::MatrixXd& resp) {
  Eigen::ArrayXd m = wlp.col(0).array();
  for (Eigen::Index j = 1; j < wlp.cols(); ++j) m = m.max(wlp.col(j).array());
  m = m.isFinite().select(m, 0.0);
  resp.resize(wlp.rows(), wlp.cols());
  Eigen::ArrayXd sum = Eigen::ArrayXd::Zero(wlp.rows());
  for (Eigen::Index j = 0; j < wlp.cols(); ++j) {
    resp.col(j) = (wlp.col(j).array() - m).exp().matrix();
    sum += resp.col(j).array();
  }
  for (Eigen::Index j = 0; j < wlp.cols(); ++j) resp.col(j).array() /= sum;
  return (m + sum.log()).mean();
}

// Squared distances of every row of x (n, d) to every centre (K, d): (n, K), column sweeps.
Eigen::MatrixXd squared_distances(const Eigen::MatrixXd& x, const Eigen::MatrixXd& centres) {
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(x.rows(), centres.rows());
  for (Eigen::Index c = 0; c < centres.rows(); ++c)
    for (Eigen::Index j = 0; j < x.cols(); ++j) out.col(c).array() += (x.col(j).array() - centres(c, j)).square();
  return out;
}

// M-step from responsibilities resp: (n, K), as sklearn's _estimate_gaussian_parameters.
Components m_step(const Eigen::MatrixXd& x, const Eigen::MatrixXd& resp, double reg_covar) {
  const Eigen::Index k = resp.cols();
  Components c;
  // 10·eps keeps an empty component from dividing by zero, as scikit-learn does.
  const Eigen::VectorXd nk = resp.colwise().sum().transpose().array() + 10.0 * std::numeric_limits<double>::epsilon();
  c.means = (resp.transpose() * x).array().colwise() / nk.array();
  c.covariances.resize(static_cast<std::size_t>(k));
  for (Eigen::Index j = 0; j < k; ++j) {
    const Eigen::MatrixXd diff = x.rowwise() - c.means.row(j);  // (n, d)
    Eigen::MatrixXd cov = (diff.array().colwise() * resp.col(j).array()).matrix().transpose() * diff / nk(j);
    cov.diagonal().array() += reg_covar;
    c.covariances[static_cast<std::size_t>(j)] = cov;
  }
  c.weights = nk / nk.sum();
  factorise_into(c, "in an EM step");
  return c;
}

// k-means++ (greedy, 2 + ⌊ln K⌋ candidates per centre, as Arthur & Vassilvitskii / sklearn)
// followed by Lloyd iterations. Returns hard labels (n).
std::vector<int> kmeans_labels(const Eigen::MatrixXd& x, int k, int max_iter, PortableRng& rng) {
  const Eigen::Index n = x.rows();
  Eigen::MatrixXd centres(k, x.cols());
  const auto sq_dist_to = [&](const Eigen::RowVectorXd& c) -> Eigen::VectorXd { return squared_distances(x, c); };
  centres.row(0) = x.row(static_cast<Eigen::Index>(rng.below(static_cast<std::uint64_t>(n))));
  Eigen::VectorXd closest = sq_dist_to(centres.row(0));
  const int n_trials = 2 + static_cast<int>(std::log(static_cast<double>(k)));
  for (int c = 1; c < k; ++c) {
    const double potential = closest.sum();
    Eigen::VectorXd cumulative(n);
    double acc = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) cumulative(i) = (acc += closest(i));
    Eigen::Index best_idx = -1;
    double best_potential = std::numeric_limits<double>::infinity();
    Eigen::VectorXd best_closest;
    for (int t = 0; t < n_trials; ++t) {
      Eigen::Index idx;
      if (potential > 0.0) {
        const double r = rng.uniform() * potential;
        // First index whose cumulative sum reaches r (numpy.searchsorted, side='left').
        const double* first = cumulative.data();
        idx = std::lower_bound(first, first + n, r) - first;
        if (idx >= n) idx = n - 1;
      } else {
        idx = static_cast<Eigen::Index>(rng.below(static_cast<std::uint64_t>(n)));
      }
      Eigen::VectorXd cand = sq_dist_to(x.row(idx)).cwiseMin(closest);
      const double pot = cand.sum();
      if (pot < best_potential) {
        best_potential = pot;
        best_idx = idx;
        best_closest = std::move(cand);
      }
    }
    centres.row(c) = x.row(best_idx);
    closest = std::move(best_closest);
  }
  std::vector<int> labels(static_cast<std::size_t>(n), -1);
  for (int it = 0; it < max_iter; ++it) {
    bool changed = false;
    const Eigen::MatrixXd dist = squared_distances(x, centres);
    for (Eigen::Index i = 0; i < n; ++i) {
      int best = 0;  // first of equal distances, like argmin
      for (int c = 1; c < k; ++c)
        if (dist(i, c) < dist(i, best)) best = c;
      if (labels[static_cast<std::size_t>(i)] != best) {
        labels[static_cast<std::size_t>(i)] = static_cast<int>(best);
        changed = true;
      }
    }
    if (!changed) break;
    Eigen::MatrixXd sums = Eigen::MatrixXd::Zero(k, x.cols());
    Eigen::VectorXd counts = Eigen::VectorXd::Zero(k);
    for (Eigen::Index i = 0; i < n; ++i) {
      sums.row(labels[static_cast<std::size_t>(i)]) += x.row(i);
      counts(labels[static_cast<std::size_t>(i)]) += 1.0;
    }
    for (int c = 0; c < k; ++c)
      if (counts(c) > 0.0) centres.row(c) = sums.row(c) / counts(c);  // an empty cluster keeps its centre
  }
  return labels;
}

// ---- d == 2 fast path ----------------------------------------------------------------------
// The brightness features are 2-D and the calibration grid fits hundreds of small mixtures, so
// this path does the same arithmetic as the general one with closed-form 2×2 algebra and
// buffers allocated once per fit() (reused across starts and iterations). The vectorised
// Eigen passes (exp, log, the k-means++ sums) are the general path's, so only the M-step sums
// differ from it in evaluation order.

struct Component2 {
  double w = 0.0, mu0 = 0.0, mu1 = 0.0;  // weight, mean
  double c00 = 0.0, c10 = 0.0, c11 = 0.0;  // covariance (lower)
  double l00 = 0.0, l10 = 0.0, l11 = 0.0;  // its lower Cholesky factor
  double half_log_det = 0.0;               // log l00 + log l11
};

[[noreturn]] void throw_not_positive_definite(Eigen::Index j, const char* when) {
  throw NumericalError("degenerate covariance: GMM component " + std::to_string(j) + " is not positive definite (" +
                       when + "); the data of this component are identical or collinear — use fewer components "
                       "or more data");
}

struct Workspace2 {
  Workspace2(Eigen::Index n, int k)
      : resp(n, k), m(n), sum(n), nk(k), closest(n), cand(n), best_closest(n), cumulative(n),
        labels(static_cast<std::size_t>(n)), comps(static_cast<std::size_t>(k)) {}
  Eigen::MatrixXd resp;  // (n, K): weighted log-probabilities, then responsibilities in place
  Eigen::ArrayXd m, sum;  // (n): row maxima, row sums of exponentials
  Eigen::VectorXd nk;     // (K)
  Eigen::VectorXd closest, cand, best_closest, cumulative;  // k-means++ (n)
  std::vector<int> labels;
  std::vector<Component2> comps;
};

// M-step from ws.resp into ws.comps (sklearn's _estimate_gaussian_parameters, 2-D).
void m_step2(const Eigen::MatrixXd& x, Workspace2& ws, double reg_covar) {
  const auto k = static_cast<Eigen::Index>(ws.comps.size());
  const auto x0 = x.col(0).array(), x1 = x.col(1).array();
  for (Eigen::Index j = 0; j < k; ++j) ws.nk(j) = ws.resp.col(j).sum() + 10.0 * std::numeric_limits<double>::epsilon();
  const double nk_total = ws.nk.sum();
  for (Eigen::Index j = 0; j < k; ++j) {
    Component2& c = ws.comps[static_cast<std::size_t>(j)];
    const auto r = ws.resp.col(j).array();
    const double nk = ws.nk(j);
    c.mu0 = (r * x0).sum() / nk;
    c.mu1 = (r * x1).sum() / nk;
    const auto d0 = x0 - c.mu0;
    const auto d1 = x1 - c.mu1;
    c.c00 = (r * d0 * d0).sum() / nk + reg_covar;
    c.c10 = (r * d1 * d0).sum() / nk;
    c.c11 = (r * d1 * d1).sum() / nk + reg_covar;
    c.w = nk / nk_total;
    // Cholesky in closed form, the same operations as Eigen's unblocked LLT.
    if (!(c.c00 > 0.0)) throw_not_positive_definite(j, "in an EM step");
    c.l00 = std::sqrt(c.c00);
    c.l10 = c.c10 / c.l00;
    const double s = c.c11 - c.l10 * c.l10;
    if (!(s > 0.0)) throw_not_positive_definite(j, "in an EM step");
    c.l11 = std::sqrt(s);
    c.half_log_det = std::log(c.l00) + std::log(c.l11);
  }
}

// E-step: responsibilities into ws.resp, returns the mean log-likelihood.
double e_step2(const Eigen::MatrixXd& x, Workspace2& ws) {
  const Eigen::Index n = x.rows();
  const auto k = static_cast<Eigen::Index>(ws.comps.size());
  const double log_2pi_term = std::log(2.0 * std::numbers::pi);  // 0.5 · d · log 2π, d = 2
  const double* x0 = x.col(0).data();
  const double* x1 = x.col(1).data();
  for (Eigen::Index j = 0; j < k; ++j) {
    const Component2& c = ws.comps[static_cast<std::size_t>(j)];
    const double cst = std::log(c.w) - log_2pi_term - c.half_log_det;
    double* out = ws.resp.col(j).data();
    double* m = ws.m.data();
    for (Eigen::Index i = 0; i < n; ++i) {
      const double y0 = (x0[i] - c.mu0) / c.l00;
      const double y1 = (x1[i] - c.mu1 - c.l10 * y0) / c.l11;
      const double v = cst - 0.5 * (y0 * y0 + y1 * y1);
      out[i] = v;
      m[i] = j == 0 ? v : std::max(m[i], v);  // the row maximum in the same pass
    }
  }
  ws.m = ws.m.isFinite().select(ws.m, 0.0);
  ws.sum.setZero();
  for (Eigen::Index j = 0; j < k; ++j) {
    ws.resp.col(j).array() = (ws.resp.col(j).array() - ws.m).exp();
    ws.sum += ws.resp.col(j).array();
  }
  for (Eigen::Index j = 0; j < k; ++j) ws.resp.col(j).array() /= ws.sum;
  return (ws.m + ws.sum.log()).mean();
}

// kmeans_labels for d == 2 into ws.labels: the same seeding draws and Lloyd rule.
void kmeans_labels2(const Eigen::MatrixXd& x, int k, int max_iter, PortableRng& rng, Workspace2& ws) {
  const Eigen::Index n = x.rows();
  const double* x0 = x.col(0).data();
  const double* x1 = x.col(1).data();
  std::vector<double> cx(static_cast<std::size_t>(k)), cy(static_cast<std::size_t>(k));
  const auto sq_dist = [&](Eigen::Index i, double a, double b) {
    const double u = x0[i] - a, v = x1[i] - b;
    return u * u + v * v;
  };
  const auto first = static_cast<Eigen::Index>(rng.below(static_cast<std::uint64_t>(n)));
  cx[0] = x0[first];
  cy[0] = x1[first];
  for (Eigen::Index i = 0; i < n; ++i) ws.closest(i) = sq_dist(i, cx[0], cy[0]);
  const int n_trials = 2 + static_cast<int>(std::log(static_cast<double>(k)));
  for (int c = 1; c < k; ++c) {
    const double potential = ws.closest.sum();
    double acc = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) ws.cumulative(i) = (acc += ws.closest(i));
    Eigen::Index best_idx = -1;
    double best_potential = std::numeric_limits<double>::infinity();
    for (int t = 0; t < n_trials; ++t) {
      Eigen::Index idx;
      if (potential > 0.0) {
        const double r = rng.uniform() * potential;
        const double* cum = ws.cumulative.data();
        idx = std::lower_bound(cum, cum + n, r) - cum;
        if (idx >= n) idx = n - 1;
      } else {
        idx = static_cast<Eigen::Index>(rng.below(static_cast<std::uint64_t>(n)));
      }
      const double a = x0[idx], b = x1[idx];
      for (Eigen::Index i = 0; i < n; ++i) ws.cand(i) = std::min(sq_dist(i, a, b), ws.closest(i));
      const double pot = ws.cand.sum();
      if (pot < best_potential) {
        best_potential = pot;
        best_idx = idx;
        ws.best_closest.swap(ws.cand);
      }
    }
    cx[static_cast<std::size_t>(c)] = x0[best_idx];
    cy[static_cast<std::size_t>(c)] = x1[best_idx];
    ws.closest.swap(ws.best_closest);
  }
  std::vector<double> sx(static_cast<std::size_t>(k)), sy(static_cast<std::size_t>(k)), cnt(static_cast<std::size_t>(k));
  std::fill(ws.labels.begin(), ws.labels.end(), -1);
  for (int it = 0; it < max_iter; ++it) {
    bool changed = false;
    for (Eigen::Index i = 0; i < n; ++i) {
      int best = 0;  // first of equal distances, like argmin
      double best_d = sq_dist(i, cx[0], cy[0]);
      for (int c = 1; c < k; ++c) {
        const double dc = sq_dist(i, cx[static_cast<std::size_t>(c)], cy[static_cast<std::size_t>(c)]);
        if (dc < best_d) {
          best_d = dc;
          best = c;
        }
      }
      if (ws.labels[static_cast<std::size_t>(i)] != best) {
        ws.labels[static_cast<std::size_t>(i)] = best;
        changed = true;
      }
    }
    if (!changed) break;
    std::fill(sx.begin(), sx.end(), 0.0);
    std::fill(sy.begin(), sy.end(), 0.0);
    std::fill(cnt.begin(), cnt.end(), 0.0);
    for (Eigen::Index i = 0; i < n; ++i) {
      const auto l = static_cast<std::size_t>(ws.labels[static_cast<std::size_t>(i)]);
      sx[l] += x0[i];
      sy[l] += x1[i];
      cnt[l] += 1.0;
    }
    for (std::size_t c = 0; c < static_cast<std::size_t>(k); ++c)
      if (cnt[c] > 0.0) {  // an empty cluster keeps its centre
        cx[c] = sx[c] / cnt[c];
        cy[c] = sy[c] / cnt[c];
      }
  }
}

struct Fit2 {
  std::vector<Component2> comps;
  double lower_bound = 0.0;
  int n_iter = 0;
  bool converged = false;
};

Fit2 fit2(const Eigen::MatrixXd& x, const GmmParams& p) {
  const int k = p.n_components;
  const Eigen::Index n = x.rows();
  Workspace2 ws(n, k);
  PortableRng master(p.seed);
  const int n_init = k == 1 ? 1 : p.n_init;
  Fit2 best;
  double best_lb = -std::numeric_limits<double>::infinity();
  for (int init = 0; init < n_init; ++init) {
    PortableRng rng(master.next_u64());
    if (k == 1) {
      ws.resp.setOnes();
    } else {
      kmeans_labels2(x, k, p.kmeans_max_iter, rng, ws);
      ws.resp.setZero();
      for (Eigen::Index i = 0; i < n; ++i) ws.resp(i, ws.labels[static_cast<std::size_t>(i)]) = 1.0;
    }
    m_step2(x, ws, p.reg_covar);
    double lb = -std::numeric_limits<double>::infinity();
    bool converged = false;
    int iter = 0;
    for (iter = 1; iter <= p.max_iter; ++iter) {
      const double prev = lb;
      lb = e_step2(x, ws);
      m_step2(x, ws, p.reg_covar);
      if (std::abs(lb - prev) < p.tol) {
        converged = true;
        break;
      }
    }
    if (lb > best_lb || init == 0) {
      best_lb = lb;
      best.comps = ws.comps;
      best.n_iter = std::min(iter, p.max_iter);
      best.converged = converged;
    }
  }
  best.lower_bound = best_lb;
  return best;
}

void check_params(const GmmParams& p) {
  require_within("n_components", p.n_components, 1, 64);
  if (!(p.tol > 0.0 && std::isfinite(p.tol))) throw InvalidArgument("tol", detail::to_text(p.tol), "finite > 0");
  require_within("max_iter", p.max_iter, 1, 100000);
  require_within("n_init", p.n_init, 1, 1000);
  require_within("kmeans_max_iter", p.kmeans_max_iter, 1, 100000);
  if (!(p.reg_covar >= 0.0 && std::isfinite(p.reg_covar)))
    throw InvalidArgument("reg_covar", detail::to_text(p.reg_covar), "finite >= 0");
}

void check_finite(const Eigen::MatrixXd& x, const char* name) {
  for (Eigen::Index i = 0; i < x.rows(); ++i)
    for (Eigen::Index j = 0; j < x.cols(); ++j)
      if (!std::isfinite(x(i, j)))
        throw InvalidArgument(name, std::string(std::isnan(x(i, j)) ? "NaN" : "inf") + " at sample " +
                                        std::to_string(i) + ", feature " + std::to_string(j),
                              "finite features");
}

// fit()'s input: enough samples for K full covariances, spanning every dimension.
void check_fit_input(const Eigen::MatrixXd& x, int k) {
  const Eigen::Index n = x.rows(), d = x.cols();
  const Eigen::Index need = static_cast<Eigen::Index>(k) * (d + 1);
  if (n < need)
    throw InvalidArgument("x.n_samples", std::to_string(n),
                          ">= K·(n_features + 1) = " + std::to_string(need) + " to fit K = " + std::to_string(k) +
                              " full-covariance components");
  {
    const Eigen::MatrixXd centred = x.rowwise() - x.colwise().mean();
    const Eigen::MatrixXd cov = centred.transpose() * centred / static_cast<double>(n);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(cov, Eigen::EigenvaluesOnly);
    const double hi = eig.eigenvalues().maxCoeff(), lo = eig.eigenvalues().minCoeff();
    if (!(hi > 0.0) || lo <= 1e-12 * hi)
      throw NumericalError("degenerate covariance: the " + std::to_string(n) + " samples span fewer than " +
                           std::to_string(d) + " dimensions (identical or collinear points; eigenvalues of their "
                           "covariance " + detail::to_text(lo) + " .. " + detail::to_text(hi) + ")");
  }
}

// The general path's result: the best of the starts.
struct FitN {
  Components best;
  double best_lb = -std::numeric_limits<double>::infinity();
  int best_iter = 0;
  bool best_converged = false;
};

// EM from n_init k-means starts, keeping the one with the best lower bound (the first on ties).
FitN fit_general(const Eigen::MatrixXd& x, const GmmParams& p) {
  const int k = p.n_components;
  const Eigen::Index n = x.rows();
  FitN f;
  PortableRng master(p.seed);
  // With one component every start gives the same model.
  const int n_init = k == 1 ? 1 : p.n_init;
  for (int init = 0; init < n_init; ++init) {
    PortableRng rng(master.next_u64());
    Eigen::MatrixXd resp = Eigen::MatrixXd::Zero(n, k);
    if (k == 1) {
      resp.setOnes();
    } else {
      const std::vector<int> labels = kmeans_labels(x, k, p.kmeans_max_iter, rng);
      for (Eigen::Index i = 0; i < n; ++i) resp(i, labels[static_cast<std::size_t>(i)]) = 1.0;
    }
    Components c = m_step(x, resp, p.reg_covar);
    double lb = -std::numeric_limits<double>::infinity();
    bool converged = false;
    int iter = 0;
    for (iter = 1; iter <= p.max_iter; ++iter) {
      const double prev = lb;
      lb = e_step(weighted_log_prob_of(c.weights, c.means, c.chol, c.half_log_det, x), resp);
      c = m_step(x, resp, p.reg_covar);
      if (std::abs(lb - prev) < p.tol) {
        converged = true;
        break;
      }
    }
    if (lb > f.best_lb || init == 0) {
      f.best_lb = lb;
      f.best = std::move(c);
      f.best_iter = std::min(iter, p.max_iter);
      f.best_converged = converged;
    }
  }
  return f;
}

}  // namespace

GaussianMixture::GaussianMixture(GmmParams params) : params_(params) { check_params(params_); }

GaussianMixture GaussianMixture::from_parameters(Eigen::VectorXd weights, Eigen::MatrixXd means,
                                                 std::vector<Eigen::MatrixXd> covariances, GmmParams params) {
  const Eigen::Index k = weights.size();
  if (k < 1) throw InvalidArgument("weights", "empty", "at least one component");
  if (means.rows() != k || means.cols() < 1)
    throw InvalidArgument("means", std::to_string(means.rows()) + " x " + std::to_string(means.cols()),
                          std::to_string(k) + " x n_features");
  if (static_cast<Eigen::Index>(covariances.size()) != k)
    throw InvalidArgument("covariances", std::to_string(covariances.size()) + " matrices", std::to_string(k));
  for (const auto& c : covariances)
    if (c.rows() != means.cols() || c.cols() != means.cols() || !c.allFinite())
      throw InvalidArgument("covariances", std::to_string(c.rows()) + " x " + std::to_string(c.cols()),
                            "finite n_features x n_features matrices");
  if (!weights.allFinite() || (weights.array() <= 0.0).any() || std::abs(weights.sum() - 1.0) > 1e-9)
    throw InvalidArgument("weights", "not positive or not summing to 1", "positive weights summing to 1");
  if (!means.allFinite()) throw InvalidArgument("means", "non-finite values", "finite means");
  params.n_components = static_cast<int>(k);
  GaussianMixture g(params);
  g.weights_ = std::move(weights);
  g.means_ = std::move(means);
  g.covariances_ = std::move(covariances);
  g.factorise();
  return g;
}

void GaussianMixture::factorise() {
  Components c;
  c.weights = weights_;
  c.means = means_;
  c.covariances = covariances_;
  factorise_into(c, "given parameters");
  chol_ = std::move(c.chol);
  half_log_det_ = std::move(c.half_log_det);
}

void GaussianMixture::fit(const Eigen::MatrixXd& x) {
  const int k = params_.n_components;
  const Eigen::Index d = x.cols();
  if (d < 1) throw InvalidArgument("x.n_features", std::to_string(d), ">= 1");
  check_finite(x, "x");
  check_fit_input(x, k);
  if (d == 2) {
    Fit2 f = fit2(x, params_);
    weights_.resize(k);
    means_.resize(k, 2);
    covariances_.assign(static_cast<std::size_t>(k), Eigen::MatrixXd(2, 2));
    for (int j = 0; j < k; ++j) {
      const Component2& c = f.comps[static_cast<std::size_t>(j)];
      weights_(j) = c.w;
      means_(j, 0) = c.mu0;
      means_(j, 1) = c.mu1;
      covariances_[static_cast<std::size_t>(j)] << c.c00, c.c10, c.c10, c.c11;
    }
    // Factorised as from_parameters() does, so a model read back predicts bit for bit the same.
    factorise();
    n_iter_ = f.n_iter;
    converged_ = f.converged;
    lower_bound_ = f.lower_bound;
    return;
  }
  FitN f = fit_general(x, params_);
  weights_ = std::move(f.best.weights);
  means_ = std::move(f.best.means);
  covariances_ = std::move(f.best.covariances);
  chol_ = std::move(f.best.chol);
  half_log_det_ = std::move(f.best.half_log_det);
  n_iter_ = f.best_iter;
  converged_ = f.best_converged;
  lower_bound_ = f.best_lb;
}

Eigen::MatrixXd GaussianMixture::weighted_log_prob(const Eigen::MatrixXd& x) const {
  if (!fitted()) throw Error("core.not_fitted", "GaussianMixture used before fit()");
  if (x.cols() != means_.cols())
    throw InvalidArgument("x.n_features", std::to_string(x.cols()), std::to_string(means_.cols()));
  check_finite(x, "x");
  return weighted_log_prob_of(weights_, means_, chol_, half_log_det_, x);
}

Eigen::VectorXd GaussianMixture::log_likelihood(const Eigen::MatrixXd& x) const {
  return log_sum_exp_rows(weighted_log_prob(x));
}

double GaussianMixture::score(const Eigen::MatrixXd& x) const {
  if (x.rows() == 0) throw InvalidArgument("x.n_samples", "0", ">= 1");
  return log_likelihood(x).mean();
}

}  // namespace reach::core
