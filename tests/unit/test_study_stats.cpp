// server/study's statistics against scipy/statsmodels: reference values written by
// scripts/gen_golden_anova.py into tests/golden/anova.json (inputs included, no Python here),
// plus closed forms of the incomplete beta and gamma functions.
#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "reach/core/errors.hpp"
#include "reach/study/stats.hpp"

namespace {

using json = nlohmann::json;
using namespace reach::study;

// Parsed once and kept alive for the whole run: the tests range-for over golden().at(...), and
// on a returned temporary that loop would read a destroyed json (ASan heap-use-after-free).
const json& golden() {
  static const json g = [] {
    std::ifstream in(std::filesystem::path(REACH_GOLDEN_DIR) / "anova.json");
    EXPECT_TRUE(in.good()) << "tests/golden/anova.json missing: run scripts/gen_golden_anova.py";
    return json::parse(in);
  }();
  return g;
}

Eigen::MatrixXd matrix(const json& rows) {
  Eigen::MatrixXd y(rows.size(), rows[0].size());
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (std::size_t j = 0; j < rows[i].size(); ++j) y(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = rows[i][j];
  return y;
}

// |a − b| ≤ rel·|b| + abs
void near(double ours, double ref, double rel, const std::string& what, double abs = 0) {
  EXPECT_LE(std::fabs(ours - ref), rel * std::fabs(ref) + abs) << what << ": ours " << ours << ", reference " << ref;
}

TEST(StudyStats, IncompleteBeta_MatchesScipyBetainc) {
  for (const auto& c : golden().at("incomplete_beta")) {
    const double a = c["a"], b = c["b"], x = c["x"], v = c["value"];
    near(incomplete_beta(a, b, x), v, 1e-12, "I_x(a,b) a=" + std::to_string(a) + " b=" + std::to_string(b), 1e-15);
  }
}

TEST(StudyStats, IncompleteBeta_ClosedForms) {
  for (double x : {0.01, 0.2, 0.5, 0.77, 0.999}) {
    EXPECT_NEAR(incomplete_beta(1.0, 1.0, x), x, 1e-14);                            // uniform
    EXPECT_NEAR(incomplete_beta(1.0, 3.0, x), 1 - std::pow(1 - x, 3), 1e-14);        // a = 1
    EXPECT_NEAR(incomplete_beta(4.0, 1.0, x), std::pow(x, 4), 1e-14);                // b = 1
    EXPECT_NEAR(incomplete_beta(0.5, 0.5, x), 2 / M_PI * std::asin(std::sqrt(x)), 1e-13);  // arcsine law
    EXPECT_NEAR(incomplete_beta(2.5, 3.5, x) + incomplete_beta(3.5, 2.5, 1 - x), 1.0, 1e-14);  // symmetry
  }
  EXPECT_NEAR(incomplete_beta(7.0, 7.0, 0.5), 0.5, 1e-14);  // symmetric about 1/2
  EXPECT_EQ(incomplete_beta(2.0, 2.0, 0.0), 0.0);
  EXPECT_EQ(incomplete_beta(2.0, 2.0, 1.0), 1.0);
}

TEST(StudyStats, IncompleteBeta_RejectsOutOfDomainArguments) {
  EXPECT_THROW(incomplete_beta(0.0, 1.0, 0.5), reach::InvalidArgument);
  EXPECT_THROW(incomplete_beta(1.0, -2.0, 0.5), reach::InvalidArgument);
  EXPECT_THROW(incomplete_beta(1.0, 1.0, 1.5), reach::InvalidArgument);
  EXPECT_THROW(incomplete_beta(1.0, 1.0, std::nan("")), reach::InvalidArgument);
}

TEST(StudyStats, IncompleteGammaAndDistributions_MatchScipy) {
  const json g = golden();
  for (const auto& c : g["incomplete_gamma_q"]) near(incomplete_gamma_q(c["a"], c["x"]), c["q"], 1e-12, "Q(a,x)", 1e-15);
  for (const auto& c : g["f_sf"]) near(f_sf(c["f"], c["df1"], c["df2"]), c["p"], 1e-11, "F sf");
  for (const auto& c : g["t_sf_two_sided"]) near(t_sf_two_sided(c["t"], c["df"]), c["p"], 1e-11, "t sf", 1e-300);
  for (const auto& c : g["chi2_sf"]) near(chi2_sf(c["x"], c["df"]), c["p"], 1e-11, "chi2 sf");
  EXPECT_NEAR(chi2_sf(4.0, 2.0), std::exp(-2.0), 1e-15);  // χ²(2) is exponential
}

TEST(StudyStats, RmAnova_MatchesTextbookFormulasAndStatsmodels) {
  for (const auto& [name, d] : golden().at("datasets").items()) {
    SCOPED_TRACE(name);
    const RmAnova r = rm_anova(matrix(d["y"]));
    const json& e = d["anova"];
    EXPECT_EQ(r.n, e["n"].get<double>());
    EXPECT_EQ(r.k, e["k"].get<double>());
    near(r.ss_conditions, e["ss_conditions"], 1e-12, "SS conditions");
    near(r.ss_subjects, e["ss_subjects"], 1e-12, "SS subjects");
    near(r.ss_error, e["ss_error"], 1e-10, "SS error");
    EXPECT_EQ(r.df1, e["df1"].get<double>());
    EXPECT_EQ(r.df2, e["df2"].get<double>());
    near(r.F, e["F"], 1e-10, "F");
    near(r.p, e["p"], 1e-9, "p");
    near(r.gg_epsilon, e["gg_epsilon"], 1e-10, "GG epsilon");
    near(r.p_gg, e["p_gg"], 1e-9, "p GG");
    near(r.partial_eta2, e["partial_eta2"], 1e-10, "partial eta2");
    near(r.mauchly_w, e["mauchly_w"], 1e-9, "Mauchly W");
    near(r.mauchly_p, e["mauchly_p"], 1e-9, "Mauchly p");
    EXPECT_EQ(r.gg_applied, r.k > 2 && e["mauchly_p"].get<double>() < 0.05);
    if (!d["statsmodels"].is_null()) {
      near(r.F, d["statsmodels"]["F"], 1e-10, "F vs statsmodels");
      near(r.p, d["statsmodels"]["p"], 1e-9, "p vs statsmodels");
    }
  }
}

TEST(StudyStats, RmAnova_BothSphericityOutcomesAreCovered) {
  const json g = golden().at("datasets");
  EXPECT_TRUE(rm_anova(matrix(g["three_conditions"]["y"])).gg_applied);
  EXPECT_FALSE(rm_anova(matrix(g["spherical"]["y"])).gg_applied);
}

TEST(StudyStats, RmAnova_TwoConditions_FIsPairedTSquared) {
  const Eigen::MatrixXd y = matrix(golden().at("datasets").at("two_conditions").at("y"));
  const RmAnova r = rm_anova(y);
  const auto t = pairwise_paired_t(y);
  ASSERT_EQ(t.size(), 1u);
  EXPECT_NEAR(r.F, t[0].t * t[0].t, 1e-10 * r.F);
  EXPECT_NEAR(r.p, t[0].p, 1e-12);
  EXPECT_EQ(r.gg_epsilon, 1.0);
}

TEST(StudyStats, RmAnova_RejectsIncompleteOrTooSmallTables) {
  EXPECT_THROW(rm_anova(Eigen::MatrixXd::Ones(1, 3)), reach::InvalidArgument);
  EXPECT_THROW(rm_anova(Eigen::MatrixXd::Ones(4, 1)), reach::InvalidArgument);
  Eigen::MatrixXd y = Eigen::MatrixXd::Random(5, 3);
  y(2, 1) = std::nan("");
  EXPECT_THROW(rm_anova(y), reach::InvalidArgument);
}

TEST(StudyStats, RmAnova_ParallelProfiles_HaveNoErrorVarianceAndNoF) {
  Eigen::MatrixXd y(4, 3);
  y << 1, 2, 3, 2, 3, 4, 5, 6, 7, 0, 1, 2;  // every subject: same differences
  const RmAnova r = rm_anova(y);
  EXPECT_TRUE(std::isnan(r.F));
  EXPECT_TRUE(std::isnan(r.p));
}

TEST(StudyStats, PairedT_MatchesScipyTtestRelWithHolm) {
  for (const auto& [name, d] : golden().at("datasets").items()) {
    SCOPED_TRACE(name);
    const auto ours = pairwise_paired_t(matrix(d["y"]));
    ASSERT_EQ(ours.size(), d["pairwise"].size());
    for (std::size_t i = 0; i < ours.size(); ++i) {
      const json& e = d["pairwise"][i];
      EXPECT_EQ(ours[i].a, e["a"].get<int>());
      EXPECT_EQ(ours[i].b, e["b"].get<int>());
      near(ours[i].mean_diff, e["mean_diff"], 1e-12, "mean diff", 1e-14);
      near(ours[i].t, e["t"], 1e-10, "t");
      near(ours[i].p, e["p"], 1e-9, "p");
      near(ours[i].p_holm, e["p_holm"], 1e-9, "p Holm");
    }
  }
}

TEST(StudyStats, Stars_FollowTheUsualThresholds) {
  EXPECT_EQ(stars(0.0004), "***");
  EXPECT_EQ(stars(0.004), "**");
  EXPECT_EQ(stars(0.04), "*");
  EXPECT_EQ(stars(0.05), "n.s.");
  EXPECT_EQ(stars(std::nan("")), "n/a");
}

}  // namespace
