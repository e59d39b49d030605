#pragma once
// The statistics of the paper's comparisons: special functions (written here, no library),
// one-way repeated-measures ANOVA with Mauchly's test and the Greenhouse–Geisser correction, and
// pairwise paired t-tests with Holm's step-down adjustment.
#include <string>
#include <vector>

#include <Eigen/Core>

namespace reach::study {

// I_x(a, b), the regularised incomplete beta function; a, b > 0, x in [0, 1]. Continued fraction
// (modified Lentz), using the symmetry I_x(a,b) = 1 − I_{1−x}(b,a) where it converges faster.
double incomplete_beta(double a, double b, double x);
// Q(a, x) = Γ(a, x)/Γ(a), the regularised upper incomplete gamma; a > 0, x ≥ 0.
double incomplete_gamma_q(double a, double x);

double f_sf(double f, double df1, double df2);        // P(F > f), F(df1, df2); df may be fractional
double t_sf_two_sided(double t, double df);           // P(|T| > |t|), Student t(df)
double chi2_sf(double x, double df);                  // P(X > x), χ²(df)

struct RmAnova {
  int n = 0, k = 0;                    // subjects (complete rows), conditions
  double ss_conditions = 0, ss_subjects = 0, ss_error = 0;
  double df1 = 0, df2 = 0;             // k−1, (n−1)(k−1)
  double F = 0, p = 1;                 // uncorrected
  double partial_eta2 = 0;             // SS_cond / (SS_cond + SS_error)
  double gg_epsilon = 1;               // Greenhouse–Geisser ε̂ in [1/(k−1), 1]
  double p_gg = 1;                     // p with df1·ε, df2·ε
  double mauchly_w = 1, mauchly_p = 1; // sphericity test (W = 1, p = 1 when k = 2)
  bool gg_applied = false;             // sphericity rejected (mauchly_p < alpha): report p_gg
  double p_reported() const { return gg_applied ? p_gg : p; }
  double df1_reported() const { return gg_applied ? df1 * gg_epsilon : df1; }
  double df2_reported() const { return gg_applied ? df2 * gg_epsilon : df2; }
};

// y: (n subjects, k conditions), every value finite; n ≥ 2, k ≥ 2. Throws InvalidArgument
// otherwise. F and p are NaN when the error variance is zero (every subject's profile parallel).
RmAnova rm_anova(const Eigen::MatrixXd& y, double sphericity_alpha = 0.05);

struct PairedT {
  int a = 0, b = 0;            // column indices
  int n = 0;
  double mean_diff = 0;        // mean(y_a − y_b)
  double t = 0, df = 0, p = 1; // two-sided, unadjusted (NaN t, p = NaN when all differences equal)
  double p_holm = 1;           // Holm-adjusted over all pairs of the call
};

// Every pair (a < b) of the columns of y (n, k), Holm step-down adjustment over the k(k−1)/2 pairs.
std::vector<PairedT> pairwise_paired_t(const Eigen::MatrixXd& y);

// "***" p < .001, "**" p < .01, "*" p < .05, "n.s." otherwise (NaN: "n/a").
std::string stars(double p);

}  // namespace reach::study
