// Behaviour of the IIR filters: the shape of the designs (gains at DC, cut-offs, notch),
// causal and zero-phase application, and the streaming filter of the online path.
#include <cmath>
#include <complex>
#include <numbers>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "test_util.hpp"
#include <Eigen/QR>

#include "reach/core/filter.hpp"

namespace {

using namespace reach::core;
constexpr double kPi = std::numbers::pi;

double gain(const Sos& sos, double f, double fs) { return std::abs(frequency_response(sos, f, fs)); }

using reach::testing::gaussian;

Eigen::RowVectorXd sinusoid(double f, double fs, int n, double phase = 0.0) {
  Eigen::RowVectorXd s(n);
  for (int i = 0; i < n; ++i) s(i) = std::sin(2.0 * kPi * f * i / fs + phase);
  return s;
}

// Least-squares a·sin + b·cos fit of y over [from, to) at frequency f.
std::pair<double, double> sin_cos_fit(const Eigen::RowVectorXd& y, double f, double fs, int from, int to) {
  Eigen::MatrixXd a(to - from, 2);
  for (int i = from; i < to; ++i) a.row(i - from) << std::sin(2.0 * kPi * f * i / fs), std::cos(2.0 * kPi * f * i / fs);
  const Eigen::Vector2d c = a.colPivHouseholderQr().solve(y.segment(from, to - from).transpose());
  return {c(0), c(1)};
}

// Frequency in (lo, hi) where |H|² crosses 0.5, by bisection; |H|² − 0.5 must change sign.
double half_power_crossing(const Sos& sos, double fs, double lo, double hi) {
  const double s_lo = gain(sos, lo, fs) * gain(sos, lo, fs) - 0.5;
  for (int it = 0; it < 200 && hi - lo > 1e-13 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    const double s_mid = gain(sos, mid, fs) * gain(sos, mid, fs) - 0.5;
    ((s_mid > 0) == (s_lo > 0) ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

// ---------------------------------------------------------------- design

TEST(Filter, Lowpass_AnyOrder_UnityDcGainAndZeroAtNyquist) {
  for (double fs : {256.0, 512.0})
    for (int order : {1, 2, 3, 4, 5, 8, 10}) {
      const Sos sos = butter_lowpass(order, 30.0, fs);
      EXPECT_NEAR(frequency_response(sos, 0.0, fs).real(), 1.0, 1e-12) << "order " << order;
      EXPECT_NEAR(frequency_response(sos, 0.0, fs).imag(), 0.0, 1e-12);
      EXPECT_LT(gain(sos, fs / 2.0, fs), 1e-12) << "order " << order;
    }
}

TEST(Filter, Butterworth_CutoffIsMinus3dB) {
  const double half = 1.0 / std::sqrt(2.0);
  for (int order : {1, 3, 4, 5, 10}) {
    EXPECT_NEAR(gain(butter_lowpass(order, 40.0, 256.0), 40.0, 256.0), half, 1e-12) << order;
    EXPECT_NEAR(gain(butter_highpass(order, 12.0, 256.0), 12.0, 256.0), half, 1e-12) << order;
    const Sos bp = butter_bandpass(order, 5.0, 60.0, 512.0);
    EXPECT_NEAR(gain(bp, 5.0, 512.0), half, 1e-12) << order;
    EXPECT_NEAR(gain(bp, 60.0, 512.0), half, 1e-12) << order;
    const Sos bs = butterworth(order, BandType::bandstop, 512.0, 45.0, 55.0);
    EXPECT_NEAR(gain(bs, 45.0, 512.0), half, 1e-12) << order;
    EXPECT_NEAR(gain(bs, 55.0, 512.0), half, 1e-12) << order;
  }
}

TEST(Filter, Highpass_BlocksDcPassesNyquist) {
  for (int order : {1, 4, 10}) {
    const Sos sos = butter_highpass(order, 12.0, 256.0);
    EXPECT_LT(gain(sos, 0.0, 256.0), 1e-12);
    EXPECT_NEAR(gain(sos, 128.0, 256.0), 1.0, 1e-12);
  }
}

TEST(Filter, Bandpass_UnityAtWarpedCentreZeroAtEdgesOfSpectrum) {
  const double fs = 256.0, f1 = 6.0, f2 = 90.0;
  const Sos sos = butter_bandpass(4, f1, f2, fs);
  // The analog prototype's centre √(w1·w2), mapped back through the bilinear warp.
  const double centre = fs / kPi * std::atan(std::sqrt(std::tan(kPi * f1 / fs) * std::tan(kPi * f2 / fs)));
  EXPECT_NEAR(gain(sos, centre, fs), 1.0, 1e-12);
  EXPECT_LT(gain(sos, 0.0, fs), 1e-12);
  EXPECT_LT(gain(sos, fs / 2.0, fs), 1e-12);
}

TEST(Filter, Lowpass_MagnitudeFallsMonotonically) {
  const Sos sos = butter_lowpass(5, 20.0, 256.0);
  double prev = gain(sos, 0.0, 256.0);
  for (double f = 0.25; f <= 128.0; f += 0.25) {
    const double g = gain(sos, f, 256.0);
    EXPECT_LE(g, prev + 1e-14) << f;
    prev = g;
  }
}

TEST(Filter, Butterworth_SectionCountAndStablePoles) {
  struct Case {
    int order;
    BandType type;
    std::size_t sections;
  };
  for (const Case& c :
       {Case{1, BandType::lowpass, 1}, Case{3, BandType::lowpass, 2}, Case{10, BandType::highpass, 5},
        Case{4, BandType::bandpass, 4}, Case{5, BandType::bandpass, 5}, Case{3, BandType::bandstop, 3}}) {
    const Sos sos = butterworth(c.order, c.type, 512.0, 10.0,
                                c.type == BandType::lowpass || c.type == BandType::highpass ? 0.0 : 100.0);
    ASSERT_EQ(sos.size(), c.sections) << "order " << c.order;
    for (const Biquad& s : sos) {
      // Both roots of z² + a1 z + a2 inside the unit circle (the stability triangle).
      EXPECT_LT(std::abs(s.a2), 1.0);
      EXPECT_LT(std::abs(s.a1), 1.0 + s.a2);
    }
  }
}

TEST(Filter, Notch_DeepAt50HzUnityFarAway) {
  for (double fs : {256.0, 512.0}) {
    const Sos sos = iir_notch(50.0, 35.0, fs);
    ASSERT_EQ(sos.size(), 1u);
    EXPECT_LT(gain(sos, 50.0, fs), 1e-12) << fs;
    EXPECT_NEAR(gain(sos, 0.0, fs), 1.0, 1e-12);
    EXPECT_NEAR(gain(sos, fs / 2.0, fs), 1.0, 1e-12);
    for (double f : {7.0, 8.0, 9.0, 12.0, 24.0}) EXPECT_GT(gain(sos, f, fs), 0.999) << f;  // SSVEP band untouched
  }
}

TEST(Filter, Notch_HalfPowerBandwidthIsF0OverQ) {
  const double fs = 512.0, f0 = 50.0, q = 35.0;
  const Sos sos = iir_notch(f0, q, fs);
  const double lo = half_power_crossing(sos, fs, 40.0, f0), hi = half_power_crossing(sos, fs, f0, 60.0);
  EXPECT_NEAR(hi - lo, f0 / q, 1e-9);
  // The edges are symmetric about f0 on the warped axis: tan(πf1/fs)·tan(πf2/fs) = tan²(πf0/fs).
  EXPECT_NEAR(std::tan(kPi * lo / fs) * std::tan(kPi * hi / fs), std::pow(std::tan(kPi * f0 / fs), 2), 1e-12);
}

TEST(Filter, Cascade_ResponseIsProductOfResponses) {
  const Sos a = butter_bandpass(4, 5.0, 60.0, 512.0), b = iir_notch(50.0, 35.0, 512.0);
  const Sos ab = cascade(a, b);
  ASSERT_EQ(ab.size(), a.size() + b.size());
  for (double f : {0.0, 3.0, 9.0, 49.0, 50.0, 77.0, 256.0}) {
    const std::complex<double> want = frequency_response(a, f, 512.0) * frequency_response(b, f, 512.0);
    EXPECT_LT(std::abs(frequency_response(ab, f, 512.0) - want), 1e-15) << f;
  }
}

TEST(Filter, DefaultPadlen_ThreeTimesTapsLessFirstOrderSections) {
  EXPECT_EQ(default_padlen(butter_lowpass(4, 30.0, 256.0)), 3 * 5);        // 2 sections
  EXPECT_EQ(default_padlen(butter_lowpass(3, 30.0, 256.0)), 3 * (5 - 1));  // one is first-order
  EXPECT_EQ(default_padlen(butter_lowpass(1, 30.0, 256.0)), 3 * (3 - 1));
  EXPECT_EQ(default_padlen(butter_bandpass(4, 5.0, 60.0, 512.0)), 27);
  EXPECT_EQ(default_padlen(iir_notch(50.0, 35.0, 512.0)), 9);
  EXPECT_EQ(default_padlen(cascade(butter_bandpass(4, 5.0, 60.0, 512.0), iir_notch(50.0, 35.0, 512.0))), 33);
}

// ---------------------------------------------------------------- causal filtering

// The same direct-form-II-transposed cascade in long double: the coefficients are the
// double ones, so the difference to sosfilt is the rounding error of the double arithmetic.
Eigen::RowVectorXd sosfilt_long_double(const Sos& sos, const Eigen::RowVectorXd& x) {
  std::vector<long double> y(x.data(), x.data() + x.size());
  for (const Biquad& s : sos) {
    long double z0 = 0, z1 = 0;
    for (long double& v : y) {
      const long double out = s.b0 * v + z0;
      z0 = s.b1 * v - s.a1 * out + z1;
      z1 = s.b2 * v - s.a2 * out;
      v = out;
    }
  }
  Eigen::RowVectorXd r(x.size());
  for (Eigen::Index i = 0; i < r.size(); ++i) r(i) = static_cast<double>(y[static_cast<std::size_t>(i)]);
  return r;
}

TEST(Filter, Sosfilt_HighOrderLowEdgeBandpass_RoundoffStaysNearMachinePrecision) {
  // Poles near z = 1 (a low band edge) must be paired with the zeros at z = +1, not −1:
  // the other pairing gives sections with enormous DC gain, and the cascade's rounding
  // errors grow with it (that pairing gave 1e-6 … 1e+3 relative error on these designs).
  struct Case {
    int order;
    double lo, hi, fs;
  };
  for (const Case& c : {Case{8, 1.0, 20.0, 256.0}, Case{10, 3.0, 40.0, 512.0}, Case{8, 1.0, 40.0, 250.0},
                        Case{16, 1.3591873692626717, 81.77447456624901, 500.0}}) {
    const Sos sos = butter_bandpass(c.order, c.lo, c.hi, c.fs);
    const Eigen::RowVectorXd x = gaussian(1, 2000, 21).row(0);
    const Eigen::RowVectorXd exact = sosfilt_long_double(sos, x);
    const double err = (sosfilt(sos, x).row(0) - exact).cwiseAbs().maxCoeff() / exact.cwiseAbs().maxCoeff();
    EXPECT_LT(err, 1e-11) << "order " << c.order << ", " << c.lo << "–" << c.hi << " Hz at " << c.fs << " Hz";
  }
}

TEST(Filter, Sosfilt_ChannelsAreFilteredIndependently) {
  const Sos sos = butter_bandpass(4, 6.0, 90.0, 256.0);
  const Eigen::MatrixXd x = gaussian(3, 300, 1);
  const Eigen::MatrixXd y = sosfilt(sos, x);
  for (int c = 0; c < 3; ++c) EXPECT_EQ(y.row(c), sosfilt(sos, x.row(c)).row(0)) << c;
}

TEST(Filter, Sosfilt_SteadyStateSinusoidHasGainAndPhaseOfH) {
  const double fs = 512.0, f = 9.0;
  const Sos sos = butter_bandpass(4, 5.0, 60.0, fs);
  const int n = 8 * 512;
  const Eigen::RowVectorXd y = sosfilt(sos, sinusoid(f, fs, n)).row(0);
  const std::complex<double> h = frequency_response(sos, f, fs);
  // After the transient, y = |H| sin(ωt + arg H) = Re(H)·sin + Im(H)·cos.
  const auto [a, b] = sin_cos_fit(y, f, fs, n / 2, n);
  EXPECT_NEAR(a, h.real(), 1e-9);
  EXPECT_NEAR(b, h.imag(), 1e-9);
}

TEST(Filter, SosfiltZi_PrimedStepResponseIsDcGainFromFirstSample) {
  for (const Sos& sos : {butter_lowpass(5, 20.0, 256.0), butterworth(3, BandType::bandstop, 512.0, 10.0, 100.0),
                         iir_notch(50.0, 35.0, 512.0), butter_bandpass(4, 5.0, 60.0, 512.0)}) {
    const double dc = frequency_response(sos, 0.0, 512.0).real();
    StreamingFilter f(sos, 1);
    f.prime(Eigen::VectorXd::Constant(1, 3.0));
    const Eigen::MatrixXd y = f.process(Eigen::MatrixXd::Constant(1, 64, 3.0));
    EXPECT_LT((y.array() - 3.0 * dc).abs().maxCoeff(), 1e-12);
  }
}

TEST(Filter, Prime_EqualsHavingSeenTheFirstSampleForever) {
  // Priming with x0 must equal filtering from zero state after a long constant run of x0.
  const Sos sos = butter_bandpass(4, 5.0, 60.0, 512.0);
  Eigen::MatrixXd x = gaussian(2, 200, 7);
  x.row(0).array() += 40.0;
  x.row(1).array() -= 15.0;
  const int lead = 20000;
  Eigen::MatrixXd long_x(2, lead + x.cols());
  long_x.leftCols(lead) = x.col(0).replicate(1, lead);
  long_x.rightCols(x.cols()) = x;
  const Eigen::MatrixXd y_long = sosfilt(sos, long_x).rightCols(x.cols());
  StreamingFilter f(sos, 2);
  f.prime(x.col(0));
  EXPECT_LT((f.process(x) - y_long).cwiseAbs().maxCoeff(), 1e-10);
}

TEST(Filter, Prime_RemovesDcStartupTransient) {
  const Sos sos = butter_bandpass(4, 5.0, 60.0, 512.0);
  Eigen::MatrixXd x = Eigen::MatrixXd::Constant(1, 512, 250.0);  // a DC offset, as raw EEG has
  StreamingFilter unprimed(sos, 1), primed(sos, 1);
  primed.prime(x.col(0));
  EXPECT_GT(unprimed.process(x).cwiseAbs().maxCoeff(), 10.0);        // the step rings
  EXPECT_LT(primed.process(x).cwiseAbs().maxCoeff(), 1e-9 * 250.0);  // nothing to ring
}

TEST(Filter, StreamingFilter_RandomChunkSizes_EqualOnePieceSosfiltBitwise) {
  const Sos sos = cascade(butter_bandpass(4, 5.0, 60.0, 512.0), iir_notch(50.0, 35.0, 512.0));
  const Eigen::MatrixXd x = gaussian(9, 3001, 11);
  const Eigen::MatrixXd whole = sosfilt(sos, x);
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> size(0, 300);
  for (int trial = 0; trial < 5; ++trial) {
    StreamingFilter f(sos, 9);
    Eigen::MatrixXd got(9, x.cols());
    Eigen::Index at = 0;
    while (at < x.cols()) {
      const Eigen::Index n = std::min<Eigen::Index>(size(rng), x.cols() - at);
      got.middleCols(at, n) = f.process(x.middleCols(at, n));
      at += n;
    }
    EXPECT_EQ((got - whole).cwiseAbs().maxCoeff(), 0.0) << "trial " << trial;
  }
}

TEST(Filter, StreamingFilter_ResetRestoresZeroState) {
  const Sos sos = butter_highpass(10, 12.0, 256.0);
  const Eigen::MatrixXd x = gaussian(2, 400, 3);
  StreamingFilter f(sos, 2);
  f.prime(Eigen::Vector2d(5.0, -1.0));
  f.process(x);
  f.reset();
  EXPECT_EQ(f.process(x), sosfilt(sos, x));
}

TEST(Filter, StreamingFilter_OutputArgumentOverloadMatchesReturning) {
  const Sos sos = butter_lowpass(3, 40.0, 256.0);
  const Eigen::MatrixXd x = gaussian(3, 100, 9);
  StreamingFilter a(sos, 3), b(sos, 3);
  Eigen::MatrixXd out;
  a.process(x.leftCols(37), out);
  EXPECT_EQ(out, b.process(x.leftCols(37)));
  a.process(x.rightCols(63), out);
  EXPECT_EQ(out, b.process(x.rightCols(63)));
}

// ---------------------------------------------------------------- zero-phase filtering

TEST(Filter, Sosfiltfilt_PassbandSinusoid_NoPhaseShift) {
  const double fs = 512.0;
  const Sos sos = butter_bandpass(4, 5.0, 60.0, fs);
  const int n = 8 * 512;  // the 5 Hz edge's start-up transients have died out 2 s in
  for (double f : {7.0, 9.0, 12.0, 30.0}) {
    const Eigen::RowVectorXd x = sinusoid(f, fs, n, 0.7);
    const Eigen::RowVectorXd y = sosfiltfilt(sos, x).row(0);
    const double g2 = std::norm(frequency_response(sos, f, fs));  // forward and back: |H|², no phase
    // In the middle (away from the padded edges) y = |H|²·x sample by sample.
    EXPECT_LT((y.segment(n / 4, n / 2) - g2 * x.segment(n / 4, n / 2)).cwiseAbs().maxCoeff(), 1e-6) << f;
    const auto [a, b] = sin_cos_fit(y, f, fs, n / 4, 3 * n / 4);
    EXPECT_NEAR(std::atan2(b, a), 0.7, 1e-6) << f;
  }
}

TEST(Filter, Sosfiltfilt_AtCutoffHalvesAmplitude) {
  const double fs = 256.0, fc = 40.0;
  const Sos sos = butter_lowpass(4, fc, fs);
  const int n = 2048;
  const Eigen::RowVectorXd y = sosfiltfilt(sos, sinusoid(fc, fs, n)).row(0);
  const auto [a, b] = sin_cos_fit(y, fc, fs, n / 4, 3 * n / 4);
  EXPECT_NEAR(std::hypot(a, b), 0.5, 1e-6);  // |H(fc)|² = 1/2
  EXPECT_NEAR(b, 0.0, 1e-6);
}

TEST(Filter, Sosfiltfilt_ConstantInput_GivesDcGainSquaredEverywhere) {
  // Odd extension of a constant is that constant, and both passes start in its steady state,
  // so there is no edge transient at all: y = H(0)²·c from the first sample to the last.
  for (const Sos& sos : {butter_lowpass(4, 20.0, 256.0), butter_bandpass(4, 6.0, 90.0, 256.0),
                         cascade(butter_lowpass(3, 40.0, 256.0), iir_notch(50.0, 35.0, 256.0))}) {
    const double dc = frequency_response(sos, 0.0, 256.0).real();
    const Eigen::MatrixXd y = sosfiltfilt(sos, Eigen::MatrixXd::Constant(2, 100, -4.0));
    EXPECT_LT((y.array() + 4.0 * dc * dc).abs().maxCoeff(), 1e-12);
  }
}

TEST(Filter, Sosfiltfilt_CustomPadlenZeroAndShortestInput) {
  const Sos sos = butter_lowpass(2, 30.0, 256.0);
  const Eigen::MatrixXd x = gaussian(1, 16, 2);
  EXPECT_NO_THROW(sosfiltfilt(sos, x, 0));
  EXPECT_NO_THROW(sosfiltfilt(sos, x, 15));  // n = padlen + 1
  EXPECT_EQ(sosfiltfilt(sos, x, 0).cols(), 16);
}

}  // namespace
