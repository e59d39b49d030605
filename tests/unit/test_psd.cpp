// Behaviour of the exact-frequency periodogram (paper eq. 3): power bookkeeping (Parseval),
// scaling, the one-sided factor, and where a sinusoid's power lands.
#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "reach/core/psd.hpp"

namespace {

using namespace reach::core;
constexpr double kPi = std::numbers::pi;

Eigen::VectorXd gaussian(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> d(0.0, 1.0);
  Eigen::VectorXd x(n);
  for (int i = 0; i < n; ++i) x(i) = d(rng);
  return x;
}

Eigen::VectorXd sinusoid(double amp, double f, double fs, int n, double phase) {
  Eigen::VectorXd x(n);
  for (int i = 0; i < n; ++i) x(i) = amp * std::sin(2.0 * kPi * f * i / fs + phase);
  return x;
}

TEST(Psd, Parseval_OneSidedBinsTimesBinWidthSumToMeanSquare) {
  // Σ_k P(k·fs/N)·(fs/N) over the one-sided bins = (1/N) Σ x², for even and odd N.
  for (int n : {256, 255, 100, 101}) {
    const double fs = 250.0;
    const Eigen::VectorXd x = gaussian(n, static_cast<unsigned>(n)).array() + 0.3;
    double total = 0.0;
    for (int k = 0; k <= n / 2; ++k) total += periodogram_at(x, k * fs / n, fs) * (fs / n);
    EXPECT_NEAR(total, x.squaredNorm() / n, 1e-12 * x.squaredNorm() / n) << "N = " << n;
  }
}

TEST(Psd, ScalingSignal_ScalesPowerBySquare) {
  const Eigen::VectorXd x = gaussian(512, 1);
  for (double f : {0.0, 7.3, 9.0, 100.0, 256.0})
    for (double a : {-3.0, 0.01, 1e3}) {
      const double p = periodogram_at(x, f, 512.0);
      EXPECT_NEAR(periodogram_at(a * x, f, 512.0), a * a * p, 1e-12 * a * a * p) << f << " Hz × " << a;
    }
}

TEST(Psd, SinusoidOnBin_PowerIsAmplitudeSquaredTimesNOverTwoFs) {
  const double fs = 512.0, f = 9.0, amp = 3.0;
  const int n = 1024;  // 18 whole cycles
  for (double phase : {0.0, 0.4, 2.0}) {
    const Eigen::VectorXd x = sinusoid(amp, f, fs, n, phase);
    EXPECT_NEAR(periodogram_at(x, f, fs), amp * amp * n / (2.0 * fs), 1e-10) << phase;
    EXPECT_LT(periodogram_at(x, 12.0, fs), 1e-20);  // other bins empty
  }
}

TEST(Psd, SinusoidOffBin_PeaksAtItsExactFrequency) {
  const double fs = 256.0, f = 9.3;  // not a bin of N = 256
  const Eigen::VectorXd x = sinusoid(1.0, f, fs, 256, 0.0);
  const double at_f = periodogram_at(x, f, fs);
  EXPECT_GT(at_f, periodogram_at(x, 9.0, fs));
  EXPECT_GT(at_f, periodogram_at(x, 10.0, fs));
}

TEST(Psd, ConstantSignal_AllPowerAtDcWithoutOneSidedFactor) {
  const double fs = 256.0, c = 2.0;
  const int n = 128;
  const Eigen::VectorXd x = Eigen::VectorXd::Constant(n, c);
  EXPECT_NEAR(periodogram_at(x, 0.0, fs), c * c * n / fs, 1e-12);  // |Σx|²/(fs N), no factor 2
  EXPECT_LT(periodogram_at(x, 2.0 * fs / n, fs), 1e-20);
}

TEST(Psd, AlternatingSignal_AllPowerAtNyquistWithoutOneSidedFactor) {
  const double fs = 256.0;
  const int n = 64;
  Eigen::VectorXd x(n);
  for (int i = 0; i < n; ++i) x(i) = i % 2 ? -1.0 : 1.0;
  EXPECT_NEAR(periodogram_at(x, fs / 2.0, fs), n / fs, 1e-12);
  EXPECT_LT(periodogram_at(x, 0.0, fs), 1e-20);
}

TEST(Psd, NoDetrending_DcOffsetStaysAtDc) {
  const Eigen::VectorXd x = gaussian(200, 3);
  const Eigen::VectorXd shifted = x.array() + 10.0;
  // The offset adds only to the DC bin (it is orthogonal to every other bin).
  const double dc = x.sum() + 10.0 * 200;  // DC bin: |Σ x|² / (fs·N), the offset included
  EXPECT_NEAR(periodogram_at(shifted, 0.0, 200.0), dc * dc / (200.0 * 200), 1e-12 * dc * dc);
  EXPECT_NEAR(periodogram_at(shifted, 13.0, 200.0), periodogram_at(x, 13.0, 200.0), 1e-9);
}

TEST(Psd, MeanPsdAt_IsMeanOverChannels) {
  Eigen::MatrixXd x(3, 300);
  for (int c = 0; c < 3; ++c) x.row(c) = gaussian(300, 10 + static_cast<unsigned>(c)).transpose();
  for (double f : {0.0, 8.0, 12.7, 128.0}) {
    double sum = 0.0;
    for (int c = 0; c < 3; ++c) sum += periodogram_at(x.row(c).transpose(), f, 256.0);
    EXPECT_NEAR(mean_psd_at(x, f, 256.0), sum / 3.0, 1e-12 * sum) << f;
  }
}

}  // namespace
