// Special functions and the repeated-measures tests (formulas: Abramowitz & Stegun 26.5.8 and
// 6.5 for the functions; Maxwell & Delaney for RM-ANOVA, Greenhouse & Geisser 1959, Mauchly 1940).
#include "reach/study/stats.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <Eigen/LU>

#include "reach/core/errors.hpp"

namespace reach::study {
namespace {

constexpr double kTiny = 1e-300;  // keeps Lentz's denominators away from zero
constexpr double kEps = 1e-16;
constexpr int kMaxIter = 10000;
const double kNaN = std::numeric_limits<double>::quiet_NaN();

// Continued fraction of I_x(a, b) (A&S 26.5.8), modified Lentz; converges for x < (a+1)/(a+b+2).
double beta_fraction(double a, double b, double x) {
  double c = 1.0, d = 1.0 - (a + b) * x / (a + 1.0);
  if (std::fabs(d) < kTiny) d = kTiny;
  d = 1.0 / d;
  double h = d;
  for (int m = 1; m <= kMaxIter; ++m) {
    const double m2 = 2.0 * m;
    // even term d_{2m}
    double num = m * (b - m) * x / ((a + m2 - 1.0) * (a + m2));
    d = 1.0 + num * d;
    if (std::fabs(d) < kTiny) d = kTiny;
    c = 1.0 + num / c;
    if (std::fabs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    h *= d * c;
    // odd term d_{2m+1}
    num = -(a + m) * (a + b + m) * x / ((a + m2) * (a + m2 + 1.0));
    d = 1.0 + num * d;
    if (std::fabs(d) < kTiny) d = kTiny;
    c = 1.0 + num / c;
    if (std::fabs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    const double delta = d * c;
    h *= delta;
    if (std::fabs(delta - 1.0) < kEps) break;
  }
  return h;
}

void need_finite_positive(const char* name, double v) {
  if (!(v > 0.0) || !std::isfinite(v)) throw InvalidArgument(name, detail::to_text(v), "a finite value > 0");
}

}  // namespace

double incomplete_beta(double a, double b, double x) {
  need_finite_positive("a", a);
  need_finite_positive("b", b);
  if (!(x >= 0.0 && x <= 1.0)) throw InvalidArgument("x", detail::to_text(x), "[0, 1]");
  if (x == 0.0) return 0.0;
  if (x == 1.0) return 1.0;
  // log of x^a (1−x)^b / B(a, b)
  const double log_front =
      std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log1p(-x);
  if (x < (a + 1.0) / (a + b + 2.0)) return std::exp(log_front) * beta_fraction(a, b, x) / a;
  return 1.0 - std::exp(log_front) * beta_fraction(b, a, 1.0 - x) / b;
}

double incomplete_gamma_q(double a, double x) {
  need_finite_positive("a", a);
  if (!(x >= 0.0) || std::isnan(x)) throw InvalidArgument("x", detail::to_text(x), ">= 0");
  if (x == 0.0) return 1.0;
  if (std::isinf(x)) return 0.0;
  const double log_front = a * std::log(x) - x - std::lgamma(a);
  if (x < a + 1.0) {
    // P(a, x) by its series (A&S 6.5.29): e^-x x^a Σ x^n / Γ(a+n+1)
    double term = 1.0 / a, sum = term;
    for (int n = 1; n <= kMaxIter; ++n) {
      term *= x / (a + n);
      sum += term;
      if (std::fabs(term) < std::fabs(sum) * kEps) break;
    }
    return 1.0 - sum * std::exp(log_front);
  }
  // Q(a, x) by its continued fraction (A&S 6.5.31), modified Lentz
  double b = x + 1.0 - a, c = 1.0 / kTiny, d = 1.0 / b, h = d;
  for (int i = 1; i <= kMaxIter; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::fabs(d) < kTiny) d = kTiny;
    c = b + an / c;
    if (std::fabs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    const double delta = d * c;
    h *= delta;
    if (std::fabs(delta - 1.0) < kEps) break;
  }
  return std::exp(log_front) * h;
}

double f_sf(double f, double df1, double df2) {
  if (std::isnan(f)) return kNaN;
  need_finite_positive("df1", df1);
  need_finite_positive("df2", df2);
  if (f <= 0.0) return 1.0;
  if (std::isinf(f)) return 0.0;
  return incomplete_beta(df2 / 2.0, df1 / 2.0, df2 / (df2 + df1 * f));
}

double t_sf_two_sided(double t, double df) {
  if (std::isnan(t)) return kNaN;
  need_finite_positive("df", df);
  if (std::isinf(t)) return 0.0;
  return incomplete_beta(df / 2.0, 0.5, df / (df + t * t));
}

double chi2_sf(double x, double df) {
  if (std::isnan(x)) return kNaN;
  need_finite_positive("df", df);
  if (x <= 0.0) return 1.0;
  return incomplete_gamma_q(df / 2.0, x / 2.0);
}

RmAnova rm_anova(const Eigen::MatrixXd& y, double sphericity_alpha) {
  const int n = static_cast<int>(y.rows()), k = static_cast<int>(y.cols());
  if (n < 2) throw InvalidArgument("subjects", std::to_string(n), ">= 2 complete rows");
  if (k < 2) throw InvalidArgument("conditions", std::to_string(k), ">= 2");
  if (!y.allFinite()) throw InvalidArgument("y", "a non-finite value", "finite values only");
  RmAnova r;
  r.n = n;
  r.k = k;
  const double grand = y.mean();
  const Eigen::RowVectorXd col_mean = y.colwise().mean();
  const Eigen::VectorXd row_mean = y.rowwise().mean();
  r.ss_conditions = n * (col_mean.array() - grand).square().sum();
  r.ss_subjects = k * (row_mean.array() - grand).square().sum();
  const double ss_total = (y.array() - grand).square().sum();
  // Residual of the additive model, summed directly (no cancellation from the subtraction).
  Eigen::MatrixXd resid = y;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < k; ++j) resid(i, j) = y(i, j) - row_mean(i) - col_mean(j) + grand;
  r.ss_error = resid.squaredNorm();
  r.df1 = k - 1;
  r.df2 = static_cast<double>(n - 1) * (k - 1);
  const double ms_error = r.ss_error / r.df2;
  const double scale = std::max(1.0, ss_total);
  if (r.ss_error <= 1e-24 * scale) {
    r.F = r.p = r.p_gg = kNaN;
  } else {
    r.F = (r.ss_conditions / r.df1) / ms_error;
    r.p = f_sf(r.F, r.df1, r.df2);
  }
  r.partial_eta2 = (r.ss_conditions + r.ss_error) > 0 ? r.ss_conditions / (r.ss_conditions + r.ss_error) : kNaN;

  // Sample covariance of the conditions (k, k), n − 1 denominator.
  const Eigen::MatrixXd centred = y.rowwise() - col_mean;
  const Eigen::MatrixXd s = centred.transpose() * centred / static_cast<double>(n - 1);
  // GG ε̂ from the double-centred covariance: tr(S*)² / ((k−1) Σ S*_ij²).
  Eigen::MatrixXd sdc = s;
  const Eigen::VectorXd s_row = s.rowwise().mean();
  const double s_all = s.mean();
  for (int i = 0; i < k; ++i)
    for (int j = 0; j < k; ++j) sdc(i, j) = s(i, j) - s_row(i) - s_row(j) + s_all;
  const double denom = (k - 1) * sdc.squaredNorm();
  r.gg_epsilon = denom > 0 ? std::clamp(sdc.trace() * sdc.trace() / denom, 1.0 / (k - 1), 1.0) : 1.0;
  if (!std::isnan(r.F)) r.p_gg = f_sf(r.F, r.df1 * r.gg_epsilon, r.df2 * r.gg_epsilon);

  // Mauchly's W on orthonormal (Helmert) contrasts C (k−1, k): W = det(CSCᵀ) / (tr(CSCᵀ)/(k−1))^(k−1).
  if (k > 2) {
    const int p = k - 1;
    Eigen::MatrixXd c = Eigen::MatrixXd::Zero(p, k);
    for (int i = 0; i < p; ++i) {
      const double norm = std::sqrt(static_cast<double>((i + 1) * (i + 2)));
      for (int j = 0; j <= i; ++j) c(i, j) = 1.0 / norm;
      c(i, i + 1) = -(i + 1) / norm;
    }
    const Eigen::MatrixXd sc = c * s * c.transpose();
    const double tr = sc.trace();
    if (tr > 0) {
      r.mauchly_w = std::clamp(sc.determinant() / std::pow(tr / p, p), 0.0, 1.0);
      const double dfm = p * (p + 1) / 2.0 - 1.0;
      const double factor = (n - 1) - (2.0 * p * p + p + 2.0) / (6.0 * p);
      if (r.mauchly_w <= 0.0)
        r.mauchly_p = 0.0;
      else if (factor > 0)
        r.mauchly_p = chi2_sf(-factor * std::log(r.mauchly_w), dfm);
      else
        r.mauchly_p = kNaN;  // too few subjects for the χ² approximation
    }
  }
  // Sphericity "fails" when Mauchly rejects it, or cannot be tested (n too small): be conservative.
  r.gg_applied = k > 2 && (std::isnan(r.mauchly_p) || r.mauchly_p < sphericity_alpha);
  return r;
}

std::vector<PairedT> pairwise_paired_t(const Eigen::MatrixXd& y) {
  const int n = static_cast<int>(y.rows()), k = static_cast<int>(y.cols());
  if (n < 2) throw InvalidArgument("subjects", std::to_string(n), ">= 2 complete rows");
  std::vector<PairedT> out;
  for (int a = 0; a < k; ++a)
    for (int b = a + 1; b < k; ++b) {
      PairedT t;
      t.a = a;
      t.b = b;
      t.n = n;
      t.df = n - 1;
      const Eigen::VectorXd d = y.col(a) - y.col(b);
      t.mean_diff = d.mean();
      const double var = (d.array() - t.mean_diff).square().sum() / (n - 1);
      if (var <= 0.0) {
        t.t = t.mean_diff == 0.0 ? kNaN : std::copysign(std::numeric_limits<double>::infinity(), t.mean_diff);
      } else {
        t.t = t.mean_diff / std::sqrt(var / n);
      }
      t.p = t_sf_two_sided(t.t, t.df);
      out.push_back(t);
    }
  // Holm: sort p ascending, p_(i) · (m − i), running maximum, capped at 1; NaN stays NaN.
  std::vector<std::size_t> order(out.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t i, std::size_t j) {
    const double pi = std::isnan(out[i].p) ? 2.0 : out[i].p, pj = std::isnan(out[j].p) ? 2.0 : out[j].p;
    return pi < pj;
  });
  const std::size_t m = std::count_if(out.begin(), out.end(), [](const PairedT& t) { return !std::isnan(t.p); });
  double running = 0.0;
  for (std::size_t r = 0; r < order.size(); ++r) {
    PairedT& t = out[order[r]];
    if (std::isnan(t.p)) {
      t.p_holm = kNaN;
      continue;
    }
    running = std::max(running, std::min(1.0, t.p * static_cast<double>(m - r)));
    t.p_holm = running;
  }
  return out;
}

std::string stars(double p) {
  if (std::isnan(p)) return "n/a";
  if (p < 0.001) return "***";
  if (p < 0.01) return "**";
  if (p < 0.05) return "*";
  return "n.s.";
}

}  // namespace reach::study
