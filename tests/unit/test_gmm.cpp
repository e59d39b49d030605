// The EM-fitted Gaussian mixture against scikit-learn (golden values from
// scripts/gen_golden_gmm.py), its determinism, and its refusals of bad input.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "reach/core/errors.hpp"
#include "reach/core/gmm.hpp"

namespace {

using json = nlohmann::json;
using namespace reach::core;

json load_gmm_golden() {
  std::ifstream in(std::filesystem::path(REACH_GOLDEN_DIR) / "gmm.json");
  if (!in) throw std::runtime_error("missing tests/golden/gmm.json (run scripts/gen_golden_gmm.py)");
  return json::parse(in);
}

Eigen::MatrixXd to_matrix(const json& rows) {
  Eigen::MatrixXd x(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(rows.at(0).size()));
  for (Eigen::Index i = 0; i < x.rows(); ++i)
    for (Eigen::Index j = 0; j < x.cols(); ++j) x(i, j) = rows.at(i).at(j).get<double>();
  return x;
}

Eigen::MatrixXd blobs(std::uint64_t seed, int n_per) {
  PortableRng rng(seed);
  Eigen::MatrixXd x(3 * n_per, 2);
  const double cx[3] = {-2.0, 0.0, 2.5}, cy[3] = {0.0, 2.0, -1.0};
  for (int c = 0; c < 3; ++c)
    for (int i = 0; i < n_per; ++i) {
      x(c * n_per + i, 0) = cx[c] + 0.5 * rng.normal();
      x(c * n_per + i, 1) = cy[c] + 0.4 * rng.normal() + 0.2 * x(c * n_per + i, 0);
    }
  return x;
}

TEST(Gmm, MeanLogLikelihoodAgreesWithScikitLearn) {
  const json g = load_gmm_golden();
  double worst = 0.0;
  std::string worst_case;
  for (const auto& c : g.at("cases")) {
    const std::string name = c.at("name").get<std::string>();
    const int k = c.at("K").get<int>();
    const Eigen::MatrixXd x = to_matrix(g.at("data").at(name));
    GmmParams p;
    p.n_components = k;
    p.reg_covar = g.at("reg_covar").get<double>();
    p.tol = g.at("tol").get<double>();
    p.max_iter = g.at("max_iter").get<int>();
    p.n_init = g.at("n_init").get<int>();
    GaussianMixture gmm(p);
    gmm.fit(x);
    const double want = c.at("score").get<double>();
    const double rel = std::abs(gmm.score(x) - want) / std::abs(want);
    EXPECT_LT(rel, 1e-3) << name << " K=" << k << ": ours " << gmm.score(x) << ", sklearn " << want;
    if (rel > worst) {
      worst = rel;
      worst_case = name + " K=" + std::to_string(k);
    }
  }
  std::cout << "[gmm golden] worst relative difference of the mean log-likelihood vs sklearn: " << worst << " ("
            << worst_case << ")\n";
}

TEST(Gmm, SameDataAndSeedGiveTheSameModelBitForBit) {
  const Eigen::MatrixXd x = blobs(7, 60);
  GmmParams p;
  p.n_components = 3;
  GaussianMixture a(p), b(p);
  a.fit(x);
  b.fit(x);
  EXPECT_EQ(a.weights(), b.weights());
  EXPECT_EQ(a.means(), b.means());
  for (int k = 0; k < 3; ++k) EXPECT_EQ(a.covariances()[k], b.covariances()[k]);
  EXPECT_EQ(a.score(x), b.score(x));
}

TEST(Gmm, FitsKnownComponents) {
  const Eigen::MatrixXd x = blobs(11, 200);
  GmmParams p;
  p.n_components = 3;
  GaussianMixture g(p);
  g.fit(x);
  EXPECT_TRUE(g.converged());
  EXPECT_NEAR(g.weights().sum(), 1.0, 1e-12);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(g.weights()(k), 1.0 / 3.0, 0.03);
  // Each true centre has a fitted mean near it.
  const double cx[3] = {-2.0, 0.0, 2.5};
  for (const double c : cx) EXPECT_LT((g.means().col(0).array() - c).abs().minCoeff(), 0.15);
}

TEST(Gmm, FromParametersReproducesLikelihood) {
  const Eigen::MatrixXd x = blobs(3, 50);
  GmmParams p;
  p.n_components = 2;
  GaussianMixture g(p);
  g.fit(x);
  const GaussianMixture h = GaussianMixture::from_parameters(g.weights(), g.means(), g.covariances(), p);
  EXPECT_EQ(g.log_likelihood(x), h.log_likelihood(x));
}

TEST(Gmm, TooFewPointsForKComponentsIsRefusedNamingTheCount) {
  GmmParams p;
  p.n_components = 4;
  GaussianMixture g(p);
  const Eigen::MatrixXd x = blobs(1, 3);  // 9 points < 4·3
  try {
    g.fit(x);
    FAIL() << "no error";
  } catch (const reach::InvalidArgument& e) {
    EXPECT_EQ(e.param(), "x.n_samples");
    EXPECT_NE(std::string(e.what()).find("K = 4"), std::string::npos) << e.what();
  }
}

TEST(Gmm, DegenerateCovarianceIsRefused) {
  Eigen::MatrixXd x(30, 2);
  for (int i = 0; i < 30; ++i) x.row(i) << i, 2.0 * i + 1.0;  // collinear
  GaussianMixture g;
  try {
    g.fit(x);
    FAIL() << "no error";
  } catch (const reach::NumericalError& e) {
    EXPECT_NE(std::string(e.what()).find("degenerate covariance"), std::string::npos) << e.what();
  }
  Eigen::MatrixXd same = Eigen::MatrixXd::Constant(30, 2, 1.5);
  EXPECT_THROW(g.fit(same), reach::NumericalError);
}

TEST(Gmm, NaNIsRefusedNamingTheSample) {
  Eigen::MatrixXd x = blobs(2, 20);
  x(17, 1) = std::numeric_limits<double>::quiet_NaN();
  GaussianMixture g;
  try {
    g.fit(x);
    FAIL() << "no error";
  } catch (const reach::InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("NaN at sample 17"), std::string::npos) << e.what();
  }
}

TEST(PortableRng, KnownSplitMix64Sequence) {
  PortableRng r(1234567);
  // Reference values of SplitMix64 (Vigna's splitmix64.c) for seed 1234567.
  EXPECT_EQ(r.next_u64(), 6457827717110365317ULL);
  EXPECT_EQ(r.next_u64(), 3203168211198807973ULL);
}

}  // namespace
