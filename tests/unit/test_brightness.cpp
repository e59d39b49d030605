// The brightness model (eq. 6–8) and its grid search on synthetic features with a known
// brightness effect, the window layout of the feature extraction, and the refusals.
#include <cmath>
#include <iostream>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "reach/core/brightness.hpp"
#include "reach/core/cca.hpp"
#include "reach/core/filter.hpp"
#include "reach/core/online.hpp"
#include "reach/core/errors.hpp"
#include "reach/core/gmm.hpp"

namespace {

using namespace reach::core;

struct Synthetic {
  Eigen::MatrixXd features;  // (n, 2) raw [rho, alpha]
  std::vector<bool> is_high;
  std::vector<int> blocks;
};

// 4 blocks × 8 trials × 13 windows like the standard protocol. Low: ρ ~ 0.55 ± 0.1, α log-normal;
// high adds `effect` standard deviations to both features.
Synthetic synthetic_features(double effect, std::uint64_t seed, int n_blocks = 4, int windows_per_class_block = 52) {
  PortableRng rng(seed);
  Synthetic s;
  const int n = n_blocks * 2 * windows_per_class_block;
  s.features.resize(n, 2);
  int r = 0;
  for (int b = 0; b < n_blocks; ++b)
    for (int high = 0; high < 2; ++high)
      for (int i = 0; i < windows_per_class_block; ++i, ++r) {
        const double z1 = rng.normal(), z2 = 0.6 * z1 + 0.8 * rng.normal();
        const double shift = high ? effect : 0.0;
        s.features(r, 0) = 0.55 + 0.1 * (z1 + shift);
        s.features(r, 1) = std::exp(1.0 + 0.5 * (z2 + shift));  // α > 0, skewed
        s.is_high.push_back(high == 1);
        s.blocks.push_back(b);
      }
  return s;
}

TEST(BrightnessModel, PosteriorDifferenceIsTanhOfHalfTheLogLikelihoodGap) {
  const Synthetic s = synthetic_features(1.0, 5);
  GmmParams p;
  p.n_components = 2;
  BrightnessModel m(p);
  m.fit(s.features, s.is_high);
  const Eigen::MatrixXd z = m.standardiser().apply(s.features.topRows(10));
  const Eigen::VectorXd lh = m.high().log_likelihood(z), ll = m.low().log_likelihood(z);
  const Eigen::VectorXd d = m.posterior_difference(s.features.topRows(10));
  for (int i = 0; i < 10; ++i) {
    const double ph = std::exp(lh(i)) / (std::exp(lh(i)) + std::exp(ll(i)));
    EXPECT_NEAR(d(i), ph - (1.0 - ph), 1e-12);
  }
  // Far outside the data the densities underflow, d stays a number in [−1, 1].
  const double far = m.posterior_difference(50.0, 1e9);
  EXPECT_TRUE(std::isfinite(far));
  EXPECT_LE(std::abs(far), 1.0);
}

TEST(BrightnessModel, StandardiserUsesTrainingMeanAndStd) {
  Eigen::MatrixXd x(4, 2);
  x << 1, 10, 2, 20, 3, 30, 4, 40;
  const Standardiser s = Standardiser::fit(x);
  EXPECT_DOUBLE_EQ(s.mean(0), 2.5);
  EXPECT_DOUBLE_EQ(s.mean(1), 25.0);
  EXPECT_DOUBLE_EQ(s.scale(0), std::sqrt(1.25));
  const Eigen::MatrixXd z = s.apply(x);
  EXPECT_NEAR(z.col(1).mean(), 0.0, 1e-15);
}

TEST(GridSearch, AccuracyRisesWithTheBrightnessEffect) {
  double prev = 0.0;
  for (const double effect : {0.0, 0.5, 1.0, 2.0}) {
    const Synthetic s = synthetic_features(effect, 42);
    const GridResult g = grid_search(s.features, s.is_high, s.blocks);
    std::cout << "[brightness] effect " << effect << " sd: Acc " << g.accuracy << " at K=" << g.n_components
              << ", sigma=" << g.sigma << "\n";
    EXPECT_EQ(g.cells.size(), 44u);
    EXPECT_EQ(g.n_folds, 4);
    EXPECT_GT(g.accuracy, prev) << "effect " << effect;
    if (effect == 0.0) {
      EXPECT_NEAR(g.accuracy, 0.5, 0.1);
    }
    if (effect == 2.0) {
      EXPECT_GT(g.accuracy, 0.85);
    }
    prev = g.accuracy;
  }
}

TEST(GridSearch, NoEffectSitsNearChanceOnAverage) {
  double sum = 0.0;
  const int n = 5;
  for (int seed = 0; seed < n; ++seed) {
    const Synthetic s = synthetic_features(0.0, 100 + static_cast<std::uint64_t>(seed));
    sum += grid_search(s.features, s.is_high, s.blocks).accuracy;
  }
  EXPECT_NEAR(sum / n, 0.5, 0.07);
}

TEST(GridSearch, ChoiceIsStableAcrossGmmSeeds) {
  const Synthetic s = synthetic_features(1.5, 9);
  GridParams p;
  const GridResult ref = grid_search(s.features, s.is_high, s.blocks, p);
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    p.gmm.seed = seed;
    const GridResult g = grid_search(s.features, s.is_high, s.blocks, p);
    EXPECT_EQ(g.n_components, ref.n_components) << "seed " << seed;
    EXPECT_EQ(g.sigma, ref.sigma) << "seed " << seed;
  }
}

TEST(GridSearch, ChoiceIsStableAcrossDataSeeds) {
  // A single Gaussian effect: the chosen σ stays near the symmetric threshold, K small.
  for (std::uint64_t seed = 20; seed < 25; ++seed) {
    const Synthetic s = synthetic_features(1.5, seed);
    const GridResult g = grid_search(s.features, s.is_high, s.blocks);
    EXPECT_LE(std::abs(g.sigma), 0.3) << "seed " << seed;
    EXPECT_GT(g.accuracy, 0.7) << "seed " << seed;
  }
}

TEST(GridSearch, TiesGoToSmallerKThenSigmaClosestToZero) {
  // Perfectly separated classes: every cell that separates them scores 1.
  Synthetic s = synthetic_features(30.0, 3);
  const GridResult g = grid_search(s.features, s.is_high, s.blocks);
  EXPECT_DOUBLE_EQ(g.accuracy, 1.0);
  EXPECT_EQ(g.n_components, 1);
  EXPECT_EQ(g.sigma, 0.0);
}

TEST(GridSearch, FewerThanTwoBlocksIsRefused) {
  const Synthetic s = synthetic_features(1.0, 1, 1);
  try {
    grid_search(s.features, s.is_high, s.blocks);
    FAIL() << "no error";
  } catch (const reach::InvalidArgument& e) {
    EXPECT_EQ(e.param(), "blocks");
    EXPECT_NE(std::string(e.what()).find("at least 2 blocks"), std::string::npos) << e.what();
  }
}

TEST(GridSearch, TooFewWindowsOfAClassForKIsRefusedNamingTheClass) {
  // 3 low windows per block: a fold trains on 9 < 4·3 low windows.
  Synthetic s = synthetic_features(1.0, 1, 4, 3);
  try {
    grid_search(s.features, s.is_high, s.blocks);
    FAIL() << "no error";
  } catch (const reach::InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("brightness windows"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("K = 4"), std::string::npos) << e.what();
  }
}

TEST(GridSearch, DegenerateClassIsRefused) {
  Synthetic s = synthetic_features(1.0, 1);
  for (Eigen::Index i = 0; i < s.features.rows(); ++i)
    if (!s.is_high[static_cast<std::size_t>(i)]) s.features.row(i) << 0.5, 3.0;  // every low window identical
  try {
    grid_search(s.features, s.is_high, s.blocks);
    FAIL() << "no error";
  } catch (const reach::NumericalError& e) {
    EXPECT_NE(std::string(e.what()).find("low-brightness"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("degenerate covariance"), std::string::npos) << e.what();
  }
}

TEST(GridSearch, NaNFeatureIsRefused) {
  Synthetic s = synthetic_features(1.0, 1);
  s.features(7, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(grid_search(s.features, s.is_high, s.blocks), reach::InvalidArgument);
}

TEST(FeatureExtraction, ThirteenWindowsOverASevenSecondTrialWithLatency) {
  FeatureParams p;
  EXPECT_EQ(windows_per_trial(static_cast<int>(std::lround(7.14 * 512)), p), 13);
  EXPECT_EQ(windows_per_trial(7 * 512, p), 12);  // the last window would need 0.14 s more
  p.window_s = 2.0;
  EXPECT_EQ(windows_per_trial(8 * 512, p), 11);
}

// A 9-channel trial of a pure SSVEP at f_hz plus seeded noise, 7.14 s at 512 Hz.
Eigen::MatrixXd ssvep_trial(double f_hz, double amp, std::uint64_t seed) {
  PortableRng rng(seed);
  const int n = static_cast<int>(std::lround(7.14 * 512.0));
  Eigen::MatrixXd x(9, n);
  for (int c = 0; c < 9; ++c)
    for (int k = 0; k < n; ++k)
      x(c, k) = amp * std::sin(2.0 * std::numbers::pi * f_hz * k / 512.0 + 0.3 * c) + 0.5 * rng.normal();
  return x;
}

TEST(FeatureExtraction, WindowsStartAfterTheLatencyAndUseTheTrueFrequency) {
  FeatureParams p;
  p.epoch_filter = EpochFilter::zero_phase;
  const std::vector<Eigen::MatrixXd> trials{ssvep_trial(9.0, 1.0, 1)};
  const FeatureSet fs = extract_features(trials, {stimulus_index(2, false)}, {0}, p);  // 9 Hz, high
  ASSERT_EQ(fs.windows.size(), 13u);
  // The same numbers by hand: zero-phase filtering, window k from sample round((0.14 + 0.5k)·512).
  // Training scores windows from shared block sums (Gram matrices), the hand-made reference from
  // each window's QR: the two agree to rounding, not bit for bit.
  OnlineDecoderParams op;
  const Eigen::MatrixXd filtered = sosfiltfilt(online_preprocessing(op), trials[0]);
  const CcaReferenceSet refs(p.frequencies_hz, 5, 512, 512.0);
  for (int k = 0; k < 13; ++k) {
    const Eigen::MatrixXd w = filtered.middleCols(std::lround((0.14 + 0.5 * k) * 512.0), 512);
    const auto& f = fs.windows[static_cast<std::size_t>(k)];
    EXPECT_NEAR(f.rho, refs.correlations(w)(2), 1e-12) << "window " << k;
    EXPECT_NEAR(f.alpha, refs.mean_psd(w, 2), 1e-12 * refs.mean_psd(w, 2)) << "window " << k;
    EXPECT_EQ(f.predicted, 2);
    EXPECT_TRUE(f.high);
    EXPECT_DOUBLE_EQ(f.start_s, 0.5 * k);
  }
  EXPECT_EQ(fs.features().rows(), 13);
}

TEST(FeatureExtraction, CausalEpochs_GiveTheOnlineDecodersFeaturesForTheSameWindows) {
  // A trial with a 2 s lead before flicker onset, filtered as the online decoder filters its
  // stream: each training window must be the decision the decoder makes at that window's end.
  FeatureParams p;
  p.lead_s = 2.0;
  const Eigen::MatrixXd lead = ssvep_trial(9.0, 0.0, 7).leftCols(1024);  // noise only
  const Eigen::MatrixXd flicker = ssvep_trial(9.0, 1.0, 1);
  Eigen::MatrixXd trial(9, lead.cols() + flicker.cols());
  trial << lead, flicker;
  const FeatureSet fs = extract_features({trial}, {stimulus_index(2, false)}, {0}, p);
  ASSERT_EQ(fs.windows.size(), 13u);
  OnlineDecoder dec(online_params(p, 9));
  Eigen::Index pushed = 0;
  for (int k = 0; k < 13; ++k) {
    const Eigen::Index end = 1024 + std::lround((0.14 + 0.5 * k) * 512.0) + 512;
    for (; pushed < end; pushed += std::min<Eigen::Index>(32, end - pushed))
      dec.push(trial.middleCols(pushed, std::min<Eigen::Index>(32, end - pushed)));
    const Decision d = dec.decide();
    const auto& f = fs.windows[static_cast<std::size_t>(k)];
    ASSERT_EQ(d.class_index, 2);
    EXPECT_NEAR(f.rho, d.rho(2), 1e-12) << "window " << k;
    EXPECT_NEAR(f.alpha, d.alpha, 1e-12 * d.alpha) << "window " << k;
  }
  // Zero-phase epochs of the same windows differ (what the causal default is for).
  p.epoch_filter = EpochFilter::zero_phase;
  const FeatureSet zp = extract_features({trial}, {stimulus_index(2, false)}, {0}, p);
  EXPECT_GT(std::abs(zp.windows[0].rho - fs.windows[0].rho), 1e-6);
}

TEST(FeatureExtraction, NegativeLeadOrUnknownFilterName_IsRefused) {
  FeatureParams p;
  p.lead_s = -0.5;
  EXPECT_THROW(extract_features({ssvep_trial(9.0, 1.0, 1)}, {4}, {0}, p), reach::InvalidArgument);
  EXPECT_EQ(epoch_filter_from_string("zero_phase"), EpochFilter::zero_phase);
  EXPECT_EQ(epoch_filter_from_string(to_string(EpochFilter::causal)), EpochFilter::causal);
  EXPECT_THROW(epoch_filter_from_string("acausal"), reach::InvalidArgument);
}

TEST(FeatureExtraction, OnlyCorrectlyClassifiedWindowsGiveFeatures) {
  // A 12 Hz response labelled as the 7 Hz stimulus: every window is misclassified.
  const std::vector<Eigen::MatrixXd> trials{ssvep_trial(12.0, 1.0, 2), ssvep_trial(8.0, 1.0, 3)};
  const FeatureSet fs = extract_features(trials, {stimulus_index(0, true), stimulus_index(1, true)}, {0, 1});
  EXPECT_EQ(fs.windows.size(), 26u);
  EXPECT_EQ(fs.features().rows(), 13);
  for (const bool h : fs.is_high()) EXPECT_FALSE(h);
  for (const int b : fs.blocks()) EXPECT_EQ(b, 1);
}

TEST(FeatureExtraction, NaNSampleIsRefusedNamingTrialChannelAndSample) {
  std::vector<Eigen::MatrixXd> trials{ssvep_trial(9.0, 1.0, 1)};
  trials[0](6, 321) = std::numeric_limits<double>::quiet_NaN();
  try {
    extract_features(trials, {4}, {0});
    FAIL() << "no error";
  } catch (const reach::InvalidArgument& e) {
    EXPECT_EQ(e.param(), "trials[0]");
    EXPECT_NE(std::string(e.what()).find("NaN at channel 6, sample 321"), std::string::npos) << e.what();
  }
}

TEST(FeatureExtraction, WindowLengthOutsideHalfToFourSecondsIsRefused) {
  FeatureParams p;
  p.window_s = 4.5;
  const std::vector<Eigen::MatrixXd> trials{ssvep_trial(9.0, 1.0, 1)};
  EXPECT_THROW(extract_features(trials, {4}, {0}, p), reach::InvalidArgument);
}

TEST(StimulusIndex, PairsClassAndBrightness) {
  EXPECT_EQ(stimulus_index(0, false), 0);
  EXPECT_EQ(stimulus_index(0, true), 1);
  EXPECT_EQ(stimulus_index(3, true), 7);
  EXPECT_EQ(stimulus_class(5), 2);
  EXPECT_TRUE(stimulus_is_high(4));
  EXPECT_FALSE(stimulus_is_high(5));
}

}  // namespace
