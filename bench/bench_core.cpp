// Benchmarks of the online decision step (OnlineDecoder::push + decide) as the server runs
// it, and of its components, so a regression shows where the time went. All inputs are
// synthetic, seeded and generated before timing; each timed iteration gets fresh samples.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <vector>

#include <benchmark/benchmark.h>
#include <Eigen/Core>

#include "reach/core/cca.hpp"
#include "reach/core/filter.hpp"
#include "reach/core/online.hpp"

namespace {

using reach::core::CcaReferenceSet;
using reach::core::OnlineDecoder;
using reach::core::OnlineDecoderParams;
using reach::core::StreamingFilter;

constexpr int kChunk = 256;            // 0.5 s of new samples per decision at 512 Hz
constexpr int kStreamChunks = 240;     // 2 min of stream before wrapping around
constexpr int kRepetitions = 15;
constexpr std::uint64_t kSeed = 20160101;

// A raw EEG-like stream (n_channels, n): per-channel DC offset, 1/f-ish drift, an SSVEP at
// one of the stimulus frequencies with harmonics that changes every 4 s, mains hum, noise.
Eigen::MatrixXd synthetic_stream(int n_channels, int n, double srate_hz, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const double freqs[] = {7.0, 8.0, 9.0, 12.0};
  Eigen::MatrixXd x(n_channels, n);
  for (int c = 0; c < n_channels; ++c) {
    const double offset = 200.0 * (uni(rng) - 0.5);
    const double gain = 0.5 + uni(rng);
    const double phase = 2.0 * std::numbers::pi * uni(rng);
    double drift = 0.0;
    for (int t = 0; t < n; ++t) {
      const double tt = t / srate_hz;
      const double f = freqs[(t / static_cast<int>(4 * srate_hz)) % 4];
      double s = 0.0;
      for (int h = 1; h <= 3; ++h) s += gain / h * std::sin(2.0 * std::numbers::pi * h * f * tt + h * phase);
      drift = 0.999 * drift + 0.05 * noise(rng);
      x(c, t) = offset + drift + s + 0.3 * std::sin(2.0 * std::numbers::pi * 50.0 * tt) + 2.0 * noise(rng);
    }
  }
  return x;
}

// The stream cut into decision-step chunks, each its own matrix as the acquisition hands it over.
const std::vector<Eigen::MatrixXd>& stream_chunks() {
  static const std::vector<Eigen::MatrixXd> chunks = [] {
    const OnlineDecoderParams p;
    const Eigen::MatrixXd x = synthetic_stream(p.n_channels, kChunk * kStreamChunks, p.srate_hz, kSeed);
    std::vector<Eigen::MatrixXd> out;
    for (int i = 0; i < kStreamChunks; ++i) out.emplace_back(x.middleCols(i * kChunk, kChunk));
    return out;
  }();
  return chunks;
}

// Filtered 1 s windows (time-ordered) taken from the stream, for the CCA and PSD benchmarks.
const std::vector<Eigen::MatrixXd>& filtered_windows() {
  static const std::vector<Eigen::MatrixXd> windows = [] {
    const OnlineDecoderParams p;
    const auto& chunks = stream_chunks();
    StreamingFilter filt(reach::core::online_preprocessing(p), p.n_channels);
    filt.prime(chunks.front().col(0));
    std::vector<Eigen::MatrixXd> out;
    Eigen::MatrixXd prev = filt.process(chunks[0]);
    for (std::size_t i = 1; i < chunks.size(); ++i) {
      Eigen::MatrixXd cur = filt.process(chunks[i]);
      Eigen::MatrixXd w(p.n_channels, 2 * kChunk);
      w << prev, cur;
      out.push_back(std::move(w));
      prev = std::move(cur);
    }
    return out;
  }();
  return windows;
}

// One online decision step: 256 new raw samples in, a decision [class, ρ, α] out.
void BM_DecisionStep(benchmark::State& state) {
  const auto& chunks = stream_chunks();
  OnlineDecoder dec{OnlineDecoderParams{}};
  std::size_t next = 0;
  auto advance = [&] { next = (next + 1) % chunks.size(); };
  // Fill the first window so that every timed step decides.
  while (!dec.ready()) dec.push(chunks[next]), advance();
  for (auto _ : state) {
    dec.push(chunks[next]);
    advance();
    reach::core::Decision d = dec.decide();
    benchmark::DoNotOptimize(d.class_index);
    benchmark::DoNotOptimize(d.alpha);
    benchmark::DoNotOptimize(d.rho.data());
    benchmark::ClobberMemory();
  }
  state.counters["decisions_per_s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

// push() alone: finiteness check, causal filter with carried state, ring-buffer copy.
void BM_Push256(benchmark::State& state) {
  const auto& chunks = stream_chunks();
  OnlineDecoder dec{OnlineDecoderParams{}};
  std::size_t next = 0;
  for (auto _ : state) {
    dec.push(chunks[next]);
    next = (next + 1) % chunks.size();
    benchmark::ClobberMemory();
  }
  benchmark::DoNotOptimize(dec.samples_seen());
}

// The causal band-pass + notch (5 sections) on 9 × 256 samples, state carried.
void BM_CausalFilter256(benchmark::State& state) {
  const OnlineDecoderParams p;
  const auto& chunks = stream_chunks();
  StreamingFilter filt(reach::core::online_preprocessing(p), p.n_channels);
  filt.prime(chunks.front().col(0));
  Eigen::MatrixXd out(p.n_channels, kChunk);
  std::size_t next = 0;
  for (auto _ : state) {
    filt.process(chunks[next], out);
    next = (next + 1) % chunks.size();
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
}

// One iteration per filtered window in turn: f(refs, window, i) with the decoder's references,
// its result kept from the optimiser.
template <class F> void over_windows(benchmark::State& state, F f) {
  const OnlineDecoderParams p;
  const auto& windows = filtered_windows();
  const CcaReferenceSet refs(p.frequencies_hz, p.n_harmonics, 2 * kChunk, p.srate_hz);
  std::size_t next = 0;
  for (auto _ : state) {
    auto out = f(refs, windows[next], next);
    next = (next + 1) % windows.size();
    benchmark::DoNotOptimize(out);
    benchmark::ClobberMemory();
  }
}

// CCA of a 9 × 512 window against 4 frequencies × 5 harmonics (precomputed bases).
void BM_CcaCorrelations(benchmark::State& state) {
  over_windows(state, [](const CcaReferenceSet& refs, const Eigen::MatrixXd& w, std::size_t) {
    return refs.correlations(w);
  });
}

// Mean PSD over 9 channels at one frequency of a 512-sample window (the α feature).
void BM_MeanPsd(benchmark::State& state) {
  const int n_freqs = static_cast<int>(OnlineDecoderParams{}.frequencies_hz.size());
  over_windows(state, [n_freqs](const CcaReferenceSet& refs, const Eigen::MatrixXd& w, std::size_t i) {
    return refs.mean_psd(w, static_cast<int>(i) % n_freqs);
  });
}

// Offline preprocessing of one epoch: zero-phase 10th-order 12 Hz high-pass at 256 Hz, 8 × 1024.
void BM_SosFiltFilt(benchmark::State& state) {
  const reach::core::Sos sos = reach::core::butter_highpass(10, 12.0, 256.0);
  const Eigen::MatrixXd epoch = synthetic_stream(8, 1024, 256.0, kSeed + 1);
  for (auto _ : state) {
    Eigen::MatrixXd y = reach::core::sosfiltfilt(sos, epoch);
    benchmark::DoNotOptimize(y.data());
    benchmark::ClobberMemory();
  }
}

#define REACH_BENCH(fn) \
  BENCHMARK(fn)->Unit(benchmark::kMicrosecond)->MinTime(0.25)->Repetitions(kRepetitions)->ReportAggregatesOnly(true)

REACH_BENCH(BM_DecisionStep);
REACH_BENCH(BM_Push256);
REACH_BENCH(BM_CausalFilter256);
REACH_BENCH(BM_CcaCorrelations);
REACH_BENCH(BM_MeanPsd);
REACH_BENCH(BM_SosFiltFilt);

}  // namespace

BENCHMARK_MAIN();
