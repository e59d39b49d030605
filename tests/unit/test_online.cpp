// Behaviour of the online decision step: however the stream is cut into chunks, the window
// and decision equal those of causally filtering the whole stream at once (primed with its
// first sample) and scoring its last window_samples() samples.
#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "reach/core/cca.hpp"
#include "reach/core/errors.hpp"
#include "reach/core/filter.hpp"
#include "reach/core/online.hpp"
#include "reach/core/psd.hpp"

namespace {

using namespace reach::core;
constexpr double kPi = std::numbers::pi;

// A raw 9-channel EEG-like stream: an SSVEP at f_hz (fundamental and 2nd harmonic, mixed
// differently into each channel), Gaussian noise, 50 Hz mains and a large DC offset per channel.
Eigen::MatrixXd raw_stream(double f_hz, int n, const OnlineDecoderParams& p, unsigned seed, double noise_sd = 1.0) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::MatrixXd mix(p.n_channels, 2);
  for (Eigen::Index i = 0; i < mix.size(); ++i) mix(i) = g(rng);
  Eigen::MatrixXd x(p.n_channels, n);
  for (int t = 0; t < n; ++t) {
    const double s1 = std::sin(2.0 * kPi * f_hz * t / p.srate_hz + 0.2);
    const double s2 = 0.4 * std::sin(2.0 * kPi * 2.0 * f_hz * t / p.srate_hz + 1.3);
    const double mains = 3.0 * std::sin(2.0 * kPi * 50.0 * t / p.srate_hz);
    for (int c = 0; c < p.n_channels; ++c)
      x(c, t) = mix(c, 0) * s1 + mix(c, 1) * s2 + mains + noise_sd * g(rng) + 100.0 * (c - 4);
  }
  return x;
}

// The decision computed from scratch: one causal pass over everything seen so far.
Decision reference_decision(const OnlineDecoderParams& p, const Eigen::MatrixXd& seen) {
  StreamingFilter f(online_preprocessing(p), p.n_channels);
  f.prime(seen.col(0));
  const Eigen::MatrixXd y = f.process(seen);
  const int w = static_cast<int>(std::lround(p.window_s * p.srate_hz));
  const Eigen::MatrixXd window = y.rightCols(w);
  const CcaReferenceSet refs(p.frequencies_hz, p.n_harmonics, w, p.srate_hz);
  Decision d;
  d.rho = refs.correlations(window);
  Eigen::Index best = 0;
  d.rho.maxCoeff(&best);
  d.class_index = static_cast<int>(best);
  d.alpha = mean_psd_at(window, p.frequencies_hz[static_cast<std::size_t>(best)], p.srate_hz);
  d.end_sample = seen.cols();
  return d;
}

void expect_same_decision(const Decision& got, const Decision& want, const std::string& where) {
  EXPECT_EQ(got.class_index, want.class_index) << where;
  EXPECT_EQ(got.end_sample, want.end_sample) << where;
  ASSERT_EQ(got.rho.size(), want.rho.size()) << where;
  EXPECT_LE((got.rho - want.rho).cwiseAbs().maxCoeff(), 1e-12) << where;
  EXPECT_NEAR(got.alpha, want.alpha, 1e-12 * std::abs(want.alpha)) << where;
}

// Pushes `x` in chunks of the given sizes (cycled), checking every decision on the way.
void run_chunked(const OnlineDecoderParams& p, const Eigen::MatrixXd& x, const std::vector<int>& sizes,
                 const std::string& name) {
  OnlineDecoder d(p);
  Eigen::Index at = 0;
  std::size_t k = 0;
  int decisions = 0;
  while (at < x.cols()) {
    const Eigen::Index n = std::min<Eigen::Index>(sizes[k++ % sizes.size()], x.cols() - at);
    d.push(x.middleCols(at, n));
    at += n;
    ASSERT_EQ(d.samples_seen(), at);
    ASSERT_EQ(d.ready(), at >= d.window_samples()) << name;
    if (d.ready()) {
      expect_same_decision(d.decide(), reference_decision(p, x.leftCols(at)), name + " @" + std::to_string(at));
      ++decisions;
    }
  }
  EXPECT_GT(decisions, 0) << name;
}

TEST(Online, HalfSecondChunks_SameDecisionsAsWholeStreamFilteredAtOnce) {
  const OnlineDecoderParams p;
  run_chunked(p, raw_stream(9.0, 5 * 512, p, 1), {256}, "0.5 s chunks");
}

TEST(Online, OddChunkSizes_SameDecisionsAsWholeStreamFilteredAtOnce) {
  const OnlineDecoderParams p;
  run_chunked(p, raw_stream(8.0, 4 * 512, p, 2), {1, 7, 13, 101, 255, 3, 511, 97, 0, 2}, "odd chunks");
}

TEST(Online, ChunkLargerThanWindow_KeepsOnlyTheNewestWindow) {
  const OnlineDecoderParams p;
  const Eigen::MatrixXd x = raw_stream(12.0, 4 * 512, p, 3);
  run_chunked(p, x, {700, 1300, 33}, "chunks larger than the window");
  run_chunked(p, x, {static_cast<int>(x.cols())}, "the whole stream in one chunk");
  run_chunked(p, x, {100, 1100}, "small, then wrapping the ring several times");
}

TEST(Online, EveryChunkingOfOneStream_GivesBitwiseEqualDecisions) {
  const OnlineDecoderParams p;
  const Eigen::MatrixXd x = raw_stream(7.0, 3 * 512, p, 4);
  const std::vector<std::vector<int>> schemes{{256}, {1, 5, 17, 333}, {1536}, {511, 2}};
  std::vector<Decision> finals;
  for (const auto& sizes : schemes) {
    OnlineDecoder d(p);
    Eigen::Index at = 0;
    for (std::size_t k = 0; at < x.cols(); ++k) {
      const Eigen::Index n = std::min<Eigen::Index>(sizes[k % sizes.size()], x.cols() - at);
      d.push(x.middleCols(at, n));
      at += n;
    }
    finals.push_back(d.decide());
  }
  for (std::size_t i = 1; i < finals.size(); ++i) {
    EXPECT_EQ(finals[i].rho, finals[0].rho) << "scheme " << i;
    EXPECT_EQ(finals[i].alpha, finals[0].alpha) << "scheme " << i;
  }
}

TEST(Online, NineChannelSsvepAt9Hz_DecidedAsClassIndex2) {
  const OnlineDecoderParams p;  // {7, 8, 9, 12} Hz, 9 channels, 512 Hz, 1 s window
  ASSERT_EQ(p.frequencies_hz, (std::vector<double>{7.0, 8.0, 9.0, 12.0}));
  OnlineDecoder d(p);
  const Eigen::MatrixXd x = raw_stream(9.0, 4 * 512, p, 5, 2.0);
  for (Eigen::Index at = 0; at < x.cols(); at += 256) {
    d.push(x.middleCols(at, 256));
    if (!d.ready()) continue;
    const Decision dec = d.decide();
    EXPECT_EQ(dec.class_index, 2) << "at sample " << d.samples_seen() << ", rho " << dec.rho.transpose();
    EXPECT_GT(dec.rho(2), 0.5);
  }
}

TEST(Online, Alpha_IsMeanPsdOfFilteredWindowAtPredictedFrequency) {
  const OnlineDecoderParams p;
  const Eigen::MatrixXd x = raw_stream(12.0, 2 * 512 + 77, p, 6);
  OnlineDecoder d(p);
  d.push(x);
  const Decision dec = d.decide();
  ASSERT_EQ(dec.class_index, 3);
  StreamingFilter f(online_preprocessing(p), p.n_channels);
  f.prime(x.col(0));
  const Eigen::MatrixXd window = f.process(x).rightCols(d.window_samples());
  const double want = mean_psd_at(window, 12.0, p.srate_hz);
  EXPECT_NEAR(dec.alpha, want, 1e-12 * want);
  EXPECT_GT(dec.alpha, mean_psd_at(window, 7.0, p.srate_hz));
}

TEST(Online, DecideBeforeFullWindow_ThrowsNotReady) {
  const OnlineDecoderParams p;
  OnlineDecoder d(p);
  const Eigen::MatrixXd x = raw_stream(9.0, 512, p, 7);
  auto expect_not_ready = [&] {
    try {
      (void)d.decide();
      ADD_FAILURE() << "decide() returned with " << d.samples_seen() << " samples";
    } catch (const reach::Error& e) {
      EXPECT_EQ(e.code(), "core.not_ready") << e.what();
    }
  };
  expect_not_ready();  // nothing yet
  d.push(x.leftCols(511));
  EXPECT_FALSE(d.ready());
  expect_not_ready();
  d.push(x.rightCols(1));
  EXPECT_TRUE(d.ready());
  EXPECT_EQ(d.decide().end_sample, 512);
}

TEST(Online, Reset_StartsOverLikeAFreshDecoder) {
  const OnlineDecoderParams p;
  const Eigen::MatrixXd a = raw_stream(7.0, 1000, p, 8), b = raw_stream(9.0, 900, p, 9);
  OnlineDecoder used(p), fresh(p);
  used.push(a);
  used.reset();
  EXPECT_EQ(used.samples_seen(), 0);
  EXPECT_FALSE(used.ready());
  used.push(b);
  fresh.push(b);
  const Decision u = used.decide(), f = fresh.decide();
  EXPECT_EQ(u.rho, f.rho);
  EXPECT_EQ(u.alpha, f.alpha);
  EXPECT_EQ(u.end_sample, 900);
}

TEST(Online, OtherWindowAndRate_SameEquivalence) {
  OnlineDecoderParams p;
  p.srate_hz = 256.0;
  p.n_channels = 8;
  p.window_s = 2.0;
  p.n_harmonics = 3;
  p.bandpass_high_hz = 45.0;
  OnlineDecoder d(p);
  EXPECT_EQ(d.window_samples(), 512);
  EXPECT_EQ(online_preprocessing(p).size(), 5u);  // 4 band-pass sections and the notch
  run_chunked(p, raw_stream(8.0, 3 * 256 + 50, p, 10), {128, 37}, "256 Hz, 2 s window");
}

// The decoder's point: a window reuses the sums of the blocks it shares with the previous one,
// whatever size the chunks arrive in (an amplifier sends 32 samples at a time).
TEST(Online, SmallChunks_WindowsReuseTheCachedBlockSums) {
  const OnlineDecoderParams p;  // 1 s window = 8 blocks of 64 samples
  const Eigen::MatrixXd x = raw_stream(9.0, 6 * 512, p, 7);
  for (int chunk : {32, 50, 256}) {
    OnlineDecoder d(p);
    int decisions = 0;
    std::int64_t next = 512;  // decide at the first chunk end past each 0.5 s mark, as the loop does
    for (Eigen::Index at = 0; at < x.cols(); at += chunk) {
      const Eigen::Index n = std::min<Eigen::Index>(chunk, x.cols() - at);
      d.push(x.middleCols(at, n));
      if (d.samples_seen() >= next) {
        (void)d.decide();
        ++decisions;
        next += 256;
      }
    }
    ASSERT_GE(decisions, 9) << chunk;
    // A window not ending on a block boundary has two partial blocks; the 6 whole ones inside
    // it (8 when aligned) come from the cache, but for the first window's.
    EXPECT_GE(d.blocks_reused(), 6 * (decisions - 1)) << "chunks of " << chunk;
  }
}

}  // namespace
