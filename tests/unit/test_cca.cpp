// Behaviour of the CCA: what ρ does for SSVEP-like windows, what it must be invariant to,
// how rank-deficient windows are handled, and that the precomputed reference set agrees
// with the one-shot functions.
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "test_util.hpp"

#include "reach/core/cca.hpp"
#include "reach/core/psd.hpp"

namespace {

using namespace reach::core;
constexpr double kPi = std::numbers::pi;

using reach::testing::gaussian;

Eigen::MatrixXd ssvep(double f, int channels, int n, double fs, double noise_sd, unsigned seed) {
  return reach::testing::mixed_ssvep(f, channels, n, fs, noise_sd, seed);
}

int argmax(const Eigen::VectorXd& v) {
  Eigen::Index i = 0;
  v.maxCoeff(&i);
  return static_cast<int>(i);
}

const std::vector<double> kFreqs{7.0, 8.0, 9.0, 12.0};

TEST(Cca, PureSinusoid_CorrelationIsOne) {
  const int n = 512;
  Eigen::MatrixXd x(3, n);
  for (int i = 0; i < n; ++i) {
    x(0, i) = 2.0 * std::sin(2.0 * kPi * 9.0 * i / 512.0 + 0.4) + 5.0;  // offset: centring removes it
    x(1, i) = std::cos(2.0 * kPi * 18.0 * i / 512.0);
    x(2, i) = std::sin(2.0 * kPi * 27.0 * i / 512.0 - 1.0);
  }
  const Eigen::MatrixXd y = cca_reference(9.0, 3, n, 512.0);
  const Eigen::VectorXd r = canonical_correlations(x, y);
  ASSERT_EQ(r.size(), 3);
  for (Eigen::Index i = 0; i < 3; ++i) EXPECT_NEAR(r(i), 1.0, 1e-12) << i;  // three shared directions
}

TEST(Cca, PureSinusoidPlusNoise_CorrelationNearOneAtRightFrequency) {
  const double fs = 512.0;
  const Eigen::MatrixXd x = ssvep(9.0, 8, 1024, fs, 0.3, 1);
  Eigen::VectorXd rho(static_cast<Eigen::Index>(kFreqs.size()));
  for (std::size_t i = 0; i < kFreqs.size(); ++i)
    rho(static_cast<Eigen::Index>(i)) = cca_correlation(x, cca_reference(kFreqs[i], 3, 1024, fs));
  EXPECT_GT(rho(2), 0.95);
  EXPECT_EQ(argmax(rho), 2);
  for (Eigen::Index i : {0, 1, 3}) EXPECT_LT(rho(i), 0.5) << kFreqs[static_cast<std::size_t>(i)] << " Hz";
}

TEST(Cca, NoisyWindow_ArgmaxFindsEachStimulusFrequency) {
  const double fs = 256.0;
  const CcaReferenceSet set(kFreqs, 3, 512, fs);
  for (std::size_t k = 0; k < kFreqs.size(); ++k) {
    const Eigen::MatrixXd x = ssvep(kFreqs[k], 8, 512, fs, 1.5, 10 + static_cast<unsigned>(k));
    EXPECT_EQ(argmax(set.correlations(x)), static_cast<int>(k)) << kFreqs[k] << " Hz";
  }
}

TEST(Cca, Correlations_DescendingInUnitIntervalMinOfRanks) {
  const Eigen::MatrixXd x = gaussian(5, 300, 2);
  for (int nh : {1, 2, 4}) {
    const Eigen::VectorXd r = canonical_correlations(x, cca_reference(10.0, nh, 300, 250.0));
    ASSERT_EQ(r.size(), std::min(5, 2 * nh)) << nh;
    for (Eigen::Index i = 0; i < r.size(); ++i) {
      EXPECT_GE(r(i), 0.0);
      EXPECT_LE(r(i), 1.0);
      if (i > 0) {
        EXPECT_LE(r(i), r(i - 1));
      }
    }
  }
}

TEST(Cca, Correlations_SymmetricInXAndY) {
  const Eigen::MatrixXd x = ssvep(8.0, 6, 400, 256.0, 1.0, 3), y = cca_reference(8.0, 2, 400, 256.0);
  const Eigen::VectorXd a = canonical_correlations(x, y), b = canonical_correlations(y, x);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Cca, ChannelScalingAndOffsets_DoNotChangeRho) {
  const Eigen::MatrixXd x = ssvep(12.0, 6, 512, 512.0, 1.0, 4), y = cca_reference(12.0, 4, 512, 512.0);
  Eigen::VectorXd scale(6);
  scale << 1e-3, 2.0, 50.0, 1e3, 0.5, -7.0;
  Eigen::MatrixXd scaled = scale.asDiagonal() * x;
  scaled.colwise() += Eigen::VectorXd::LinSpaced(6, -100.0, 300.0);  // DC offsets per channel
  const Eigen::VectorXd a = canonical_correlations(x, y), b = canonical_correlations(scaled, y);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-10);
}

TEST(Cca, ChannelMixing_DoesNotChangeRho) {
  const Eigen::MatrixXd x = ssvep(7.0, 8, 512, 256.0, 1.0, 5), y = cca_reference(7.0, 3, 512, 256.0);
  const Eigen::MatrixXd mix = gaussian(8, 8, 6) + 3.0 * Eigen::MatrixXd::Identity(8, 8);  // invertible
  const Eigen::VectorXd a = canonical_correlations(x, y), b = canonical_correlations(mix * x, y);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-10);
}

TEST(Cca, ReferencePhase_DoesNotChangeRho) {
  // A later start sample is a phase shift of every harmonic: same span of sin and cos.
  const Eigen::MatrixXd x = ssvep(9.0, 8, 512, 512.0, 1.0, 7);
  const double a = cca_correlation(x, cca_reference(9.0, 5, 512, 512.0));
  for (long start : {1L, 37L, 1000L, 123457L})
    EXPECT_NEAR(cca_correlation(x, cca_reference(9.0, 5, 512, 512.0, start)), a, 1e-10) << start;
}

TEST(Cca, DuplicatedChannel_GivesSameRhoNotInflated) {
  const Eigen::MatrixXd x = ssvep(8.0, 6, 512, 256.0, 1.0, 8), y = cca_reference(8.0, 3, 512, 256.0);
  Eigen::MatrixXd dup(7, 512);
  dup << x, x.row(2);
  const Eigen::VectorXd a = canonical_correlations(x, y), b = canonical_correlations(dup, y);
  ASSERT_EQ(b.size(), a.size()) << "the copy must not count as a variable";
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-12);
  Eigen::MatrixXd combo(7, 512);  // a linear combination of two channels, plus an offset
  combo << x, 2.0 * x.row(0) - 0.5 * x.row(4) + Eigen::RowVectorXd::Constant(512, 3.0);
  const Eigen::VectorXd c = canonical_correlations(combo, y);
  ASSERT_EQ(c.size(), a.size());
  EXPECT_LT((a - c).cwiseAbs().maxCoeff(), 1e-10);
}

TEST(Cca, FlatChannel_GivesSameRhoNotInflated) {
  const Eigen::MatrixXd x = ssvep(12.0, 6, 512, 512.0, 1.0, 9), y = cca_reference(12.0, 2, 512, 512.0);
  Eigen::MatrixXd flat(7, 512);
  flat << x, Eigen::RowVectorXd::Constant(512, 0.1);  // a disconnected electrode at a DC level
  const Eigen::VectorXd a = canonical_correlations(x, y), b = canonical_correlations(flat, y);
  ASSERT_EQ(b.size(), a.size());
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Cca, AllFlatWindow_RhoZeroNoCorrelations) {
  const Eigen::MatrixXd x = Eigen::MatrixXd::Constant(4, 256, 2.5), y = cca_reference(8.0, 2, 256, 256.0);
  EXPECT_EQ(canonical_correlations(x, y).size(), 0);
  EXPECT_EQ(cca_correlation(x, y), 0.0);
  const CcaReferenceSet set(kFreqs, 2, 256, 256.0);
  EXPECT_EQ(set.correlations(x), Eigen::VectorXd::Zero(4));
}

TEST(Cca, MoreChannelsThanSamples_StillBoundedByOne) {
  const Eigen::MatrixXd x = gaussian(20, 16, 10), y = cca_reference(10.0, 2, 16, 128.0);
  const Eigen::VectorXd r = canonical_correlations(x, y);
  ASSERT_EQ(r.size(), 4);  // centred X spans 15 dimensions, which contain Y's 4
  for (Eigen::Index i = 0; i < r.size(); ++i) EXPECT_NEAR(r(i), 1.0, 1e-10);
  EXPECT_LE(cca_correlation(x, y), 1.0);
}

TEST(Cca, CentredOrthonormalBasis_OrthonormalCentredOfRankSize) {
  Eigen::MatrixXd a(5, 200);
  a << gaussian(3, 200, 11), gaussian(1, 200, 12).array() + 4.0, Eigen::RowVectorXd::Constant(200, 7.0);
  const Eigen::MatrixXd q = centred_orthonormal_basis(a);
  ASSERT_EQ(q.rows(), 200);
  ASSERT_EQ(q.cols(), 4);  // the constant row has no centred variance
  EXPECT_LT((q.transpose() * q - Eigen::MatrixXd::Identity(4, 4)).cwiseAbs().maxCoeff(), 1e-13);
  EXPECT_LT(q.colwise().sum().cwiseAbs().maxCoeff(), 1e-12);  // orthogonal to the constant
}

TEST(Cca, Reference_RowsAreSinCosOfHarmonicsAndStartSampleContinues) {
  const Eigen::MatrixXd y = cca_reference(10.0, 3, 64, 256.0);
  ASSERT_EQ(y.rows(), 6);
  ASSERT_EQ(y.cols(), 64);
  for (int h = 1; h <= 3; ++h)
    for (int n : {0, 1, 17, 63}) {
      EXPECT_NEAR(y(2 * (h - 1), n), std::sin(2.0 * kPi * h * 10.0 * n / 256.0), 1e-14);
      EXPECT_NEAR(y(2 * (h - 1) + 1, n), std::cos(2.0 * kPi * h * 10.0 * n / 256.0), 1e-14);
    }
  const Eigen::MatrixXd later = cca_reference(10.0, 3, 32, 256.0, 32);
  EXPECT_LT((later - y.rightCols(32)).cwiseAbs().maxCoeff(), 1e-13);
}

TEST(Cca, ReferenceSet_CorrelationsEqualCcaCorrelationPerFrequency) {
  const double fs = 512.0;
  const int n = 512;
  const CcaReferenceSet set(kFreqs, 5, n, fs);
  EXPECT_EQ(set.n_samples(), n);
  EXPECT_EQ(set.n_harmonics(), 5);
  EXPECT_EQ(set.frequencies_hz(), kFreqs);
  Eigen::MatrixXd rank_deficient(9, n);
  const Eigen::MatrixXd base = ssvep(8.0, 8, n, fs, 1.0, 13);
  rank_deficient << base, base.row(3);  // takes the pivoted fall-back path
  for (const Eigen::MatrixXd& x : {base, rank_deficient, Eigen::MatrixXd(gaussian(3, n, 14))}) {
    const Eigen::VectorXd rho = set.correlations(x);
    ASSERT_EQ(rho.size(), 4);
    for (std::size_t i = 0; i < kFreqs.size(); ++i)
      EXPECT_NEAR(rho(static_cast<Eigen::Index>(i)), cca_correlation(x, cca_reference(kFreqs[i], 5, n, fs)), 1e-12)
          << kFreqs[i] << " Hz, " << x.rows() << " channels";
  }
}

TEST(Cca, ReferenceSet_MeanPsdEqualsMeanPsdAt) {
  const double fs = 256.0;
  const int n = 300;  // not a whole number of cycles: the exact-frequency periodogram
  const CcaReferenceSet set({7.0, 8.5, 12.25}, 2, n, fs);
  const Eigen::MatrixXd x = ssvep(8.5, 5, n, fs, 0.7, 15);
  for (int i = 0; i < 3; ++i) {
    const double want = mean_psd_at(x, set.frequencies_hz()[static_cast<std::size_t>(i)], fs);
    EXPECT_NEAR(set.mean_psd(x, i), want, 1e-12 * want) << i;
  }
}

}  // namespace
