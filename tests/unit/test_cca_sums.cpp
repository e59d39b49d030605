// The sums path of the CCA (block sums in absolute time, Gram matrices, Cholesky, the
// largest-eigenvalue solver) against the QR path it replaces in the online decoder and in
// training: the same ρ and α to rounding, the same fallback when the window is ill-conditioned.
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "test_util.hpp"
#include <Eigen/Eigenvalues>

#include "reach/core/cca.hpp"
#include "reach/core/errors.hpp"

namespace {

using namespace reach::core;
constexpr double kPi = std::numbers::pi;

using reach::testing::gaussian;

// Channels mixing an SSVEP at f (and 2f) with its own phase, noise, and per-channel offsets.
Eigen::MatrixXd ssvep(double f, int channels, int n, double fs, long t0, unsigned seed) {
  Eigen::MatrixXd x = reach::testing::mixed_ssvep(f, channels, n, fs, 1.5, seed, t0);
  x.colwise() += 5.0 * Eigen::VectorXd::LinSpaced(channels, -1.0, 1.0);
  return x;
}

double top_eigenvalue_reference(const Eigen::MatrixXd& a) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(a, Eigen::EigenvaluesOnly);
  return eig.eigenvalues()(a.rows() - 1);
}

TEST(LargestEigenvalue, RandomSymmetricMatrices_MatchTheFullSolver) {
  for (int n = 1; n <= 12; ++n)
    for (unsigned seed = 0; seed < 20; ++seed) {
      const Eigen::MatrixXd g = gaussian(n, n + 1, 100 * n + seed);
      const Eigen::MatrixXd psd = g * g.transpose();                       // PSD, as in CCA
      const Eigen::MatrixXd sym = (g.leftCols(n) + g.leftCols(n).transpose()) / 2;  // indefinite
      EXPECT_NEAR(largest_eigenvalue(psd), top_eigenvalue_reference(psd), 1e-13 * psd.norm()) << n << "/" << seed;
      EXPECT_NEAR(largest_eigenvalue(sym), top_eigenvalue_reference(sym), 1e-13 * sym.norm()) << n << "/" << seed;
    }
}

TEST(LargestEigenvalue, RepeatedAndDegenerateSpectra_StillExact) {
  EXPECT_DOUBLE_EQ(largest_eigenvalue(Eigen::MatrixXd::Identity(9, 9)), 1.0);
  EXPECT_EQ(largest_eigenvalue(Eigen::MatrixXd::Zero(9, 9)), 0.0);
  Eigen::VectorXd d(9);
  d << 0.1, 0.7, 0.7, 0.2, 0.7, 0.0, 0.3, 0.7, 0.05;  // the top eigenvalue four times
  const Eigen::MatrixXd q = Eigen::HouseholderQR<Eigen::MatrixXd>(gaussian(9, 9, 7)).householderQ();
  EXPECT_NEAR(largest_eigenvalue(q * d.asDiagonal() * q.transpose()), 0.7, 1e-14);
  const Eigen::VectorXd v = gaussian(9, 1, 8);
  EXPECT_NEAR(largest_eigenvalue(v * v.transpose()), v.squaredNorm(), 1e-13 * v.squaredNorm());  // rank 1
  EXPECT_NEAR(largest_eigenvalue(-Eigen::MatrixXd::Identity(4, 4)), -1.0, 1e-15);
}

TEST(CcaSums, SumsPath_EqualsQrPathOnSsvepWindows_AtAnyStreamTime) {
  const CcaReferenceSet refs({7.0, 8.0, 9.0, 12.0}, 5, 512, 512.0);
  // Late stream times check the absolute-phase rotation (10 h of 512 Hz is 1.8e7 samples).
  for (long t0 : {0L, 64L, 71L, 100000L, 18432001L}) {
    for (unsigned seed = 0; seed < 4; ++seed) {
      const Eigen::MatrixXd x = ssvep(9.0, 9, 512, 512.0, t0, seed);
      CcaSums sums;
      refs.accumulate(x, t0, sums);
      const auto fast = refs.correlations(sums, t0);
      ASSERT_TRUE(fast.has_value()) << t0;
      const Eigen::VectorXd want = refs.correlations(x);
      EXPECT_LE((*fast - want).cwiseAbs().maxCoeff(), 1e-12) << "t0 " << t0 << " seed " << seed;
      for (int i = 0; i < 4; ++i)
        EXPECT_NEAR(refs.mean_psd(sums, i), refs.mean_psd(x, i), 1e-12 * refs.mean_psd(x, i)) << t0;
    }
  }
}

TEST(CcaSums, SumsOfAdjacentSpansAdd_WhateverTheSplit) {
  const CcaReferenceSet refs({8.0, 12.0}, 3, 300, 250.0);
  const Eigen::MatrixXd x = ssvep(8.0, 5, 300, 250.0, 1000, 3);
  CcaSums whole;
  refs.accumulate(x, 1000, whole);
  for (Eigen::Index cut : {1, 63, 64, 65, 150, 299}) {
    CcaSums a, b;
    refs.accumulate(x.leftCols(cut), 1000, a);
    refs.accumulate(x.rightCols(300 - cut), 1000 + cut, b);
    a += b;
    EXPECT_EQ(a.n, 300);
    EXPECT_LE((a.xy - whole.xy).cwiseAbs().maxCoeff(), 1e-10 * whole.xy.cwiseAbs().maxCoeff()) << cut;
    EXPECT_LE((a.xx - whole.xx).cwiseAbs().maxCoeff(), 1e-12 * whole.xx.cwiseAbs().maxCoeff()) << cut;
    EXPECT_LE((*refs.correlations(a, 1000) - refs.correlations(x)).cwiseAbs().maxCoeff(), 1e-12) << cut;
  }
}

TEST(CcaSums, DuplicatedOrFlatChannel_FallsBackInsteadOfGuessing) {
  const CcaReferenceSet refs({7.0, 8.0, 9.0, 12.0}, 5, 512, 512.0);
  Eigen::MatrixXd dup = ssvep(7.0, 9, 512, 512.0, 0, 5);
  dup.row(4) = dup.row(2);
  Eigen::MatrixXd flat = ssvep(7.0, 9, 512, 512.0, 0, 6);
  flat.row(8).setConstant(3.0);
  for (const Eigen::MatrixXd* x : {&dup, &flat}) {
    CcaSums sums;
    refs.accumulate(*x, 0, sums);
    EXPECT_FALSE(refs.correlations(sums, 0).has_value());
  }
  CcaSums wrong;
  refs.accumulate(dup.leftCols(500), 0, wrong);
  EXPECT_THROW((void)refs.correlations(wrong, 0), reach::InvalidArgument);  // 500 samples, not 512
}

TEST(CcaSums, SegmentWindows_EqualDirectSums_AlignedOrNot) {
  const CcaReferenceSet refs({7.0, 8.0, 9.0, 12.0}, 5, 512, 512.0);
  const Eigen::MatrixXd x = ssvep(12.0, 9, 3584, 512.0, 0, 9);
  const CcaSegmentSums segment(refs, x, 72);
  for (Eigen::Index start : {0, 10, 72, 100, 72 + 256, 72 + 11 * 256, 3584 - 512}) {
    const CcaSums got = segment.window(start, 512);
    CcaSums want;
    refs.accumulate(x.middleCols(start, 512), start, want);
    EXPECT_EQ(got.n, 512);
    EXPECT_LE((got.xy - want.xy).cwiseAbs().maxCoeff(), 1e-10 * want.xy.cwiseAbs().maxCoeff()) << start;
    EXPECT_LE((*refs.correlations(got, start) - refs.correlations(x.middleCols(start, 512))).cwiseAbs().maxCoeff(), 1e-12)
        << start;
  }
  EXPECT_THROW((void)segment.window(3584 - 100, 512), reach::InvalidArgument);
}

}  // namespace
