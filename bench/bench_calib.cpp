// Training a calibration model on the standard protocol: 4 blocks × 8 trials of
// 7.14 s (7 s of flicker + the 0.14 s latency), 9 channels, 512 Hz — zero-phase filtering,
// 416 windows of CCA + PSD, the 44-cell grid with 4 folds, the refit. The synthetic trials
// are generated once, seeded, before timing.
#include <cmath>
#include <cstdint>
#include <numbers>
#include <vector>

#include <benchmark/benchmark.h>
#include <Eigen/Core>

#include "reach/calib/train.hpp"
#include "reach/core/brightness.hpp"
#include "reach/core/gmm.hpp"

namespace {

using namespace reach;

struct Protocol {
  std::vector<Eigen::MatrixXd> trials;
  std::vector<int> stimuli, blocks;
};

// The same kind of data as tests/unit/test_calib_model.cpp: SSVEP (fundamental + 2nd
// harmonic), brighter = larger amplitude, white noise, mains, DC offsets.
const Protocol& protocol() {
  static const Protocol p = [] {
    constexpr double kFs = 512.0;
    const int n = static_cast<int>(std::lround(7.14 * kFs));
    const double freqs[4] = {7.0, 8.0, 9.0, 12.0};
    core::PortableRng rng(2023);
    Protocol out;
    for (int b = 0; b < 4; ++b)
      for (int s = 0; s < 8; ++s) {
        const double amp = (s % 2 == 0 ? 1.0 : 0.75) * (1.0 + 0.15 * rng.normal());
        const double ph = 2.0 * std::numbers::pi * rng.uniform();
        Eigen::MatrixXd x(9, n);
        for (int c = 0; c < 9; ++c)
          for (int k = 0; k < n; ++k) {
            const double w = 2.0 * std::numbers::pi * freqs[s / 2] * k / kFs + ph + 0.2 * c;
            x(c, k) = 20.0 * c + amp * (0.5 + 0.1 * c) * (std::sin(w) + 0.4 * std::sin(2.0 * w)) + 4.0 * rng.normal() +
                      2.0 * std::sin(2.0 * std::numbers::pi * 50.0 * k / kFs);
          }
        out.trials.push_back(std::move(x));
        out.stimuli.push_back(s);
        out.blocks.push_back(b);
      }
    return out;
  }();
  return p;
}

// The numpy + scikit-learn reference (scripts/bench_calib_numpy.py) filters each epoch
// forward-backward, so the figure compared with it uses zero-phase epochs too; the default
// causal epochs (one forward pass) are cheaper.
core::FeatureParams zero_phase() {
  core::FeatureParams f;
  f.epoch_filter = core::EpochFilter::zero_phase;
  return f;
}

void BM_CalibrationTrain(benchmark::State& state) {
  const Protocol& p = protocol();
  calib::TrainParams tp;
  tp.features = zero_phase();
  tp.created_utc = "2026-01-01T00:00:00Z";
  for (auto _ : state) {
    auto r = calib::train(p.trials, p.stimuli, p.blocks, tp);
    benchmark::DoNotOptimize(r.model.d_m);
  }
}
BENCHMARK(BM_CalibrationTrain)->Unit(benchmark::kMillisecond)->Repetitions(15)->ReportAggregatesOnly(true);

void BM_CalibrationFeatures(benchmark::State& state) {
  const Protocol& p = protocol();
  for (auto _ : state) {
    auto fs = core::extract_features(p.trials, p.stimuli, p.blocks, zero_phase());
    benchmark::DoNotOptimize(fs.windows.data());
  }
}
BENCHMARK(BM_CalibrationFeatures)->Unit(benchmark::kMillisecond)->Repetitions(15)->ReportAggregatesOnly(true);

void BM_CalibrationGrid(benchmark::State& state) {
  const core::FeatureSet fs = core::extract_features(protocol().trials, protocol().stimuli, protocol().blocks, zero_phase());
  const Eigen::MatrixXd f = fs.features();
  const auto hi = fs.is_high();
  const auto bl = fs.blocks();
  for (auto _ : state) {
    auto g = core::grid_search(f, hi, bl);
    benchmark::DoNotOptimize(g.accuracy);
  }
}
BENCHMARK(BM_CalibrationGrid)->Unit(benchmark::kMillisecond)->Repetitions(15)->ReportAggregatesOnly(true);

}  // namespace

BENCHMARK_MAIN();
