#pragma once
// Training a calibration model from recorded calibration trials: zero-phase
// pre-processing, sliding-window CCA features, the leave-one-block-out grid over (K, σ), the
// refit on all blocks, d_m and v_cons; with the report the operator sees.
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include "reach/calib/model.hpp"

namespace reach::calib {

struct TrainParams {
  core::FeatureParams features{};  // window_s = d, 0.5–4 s
  core::GridParams grid{};         // K ∈ {1..4}, σ ∈ {−0.5, …, 0.5}, EM settings
  double v_low_px_s = 18.0;
  double v_high_px_s = 36.0;
  std::vector<std::string> channel_names = default_channel_names();  // one per trial row
  std::string created_utc;         // empty: now
  std::string software_version;    // empty: this build's version
};

struct BlockAccuracy {
  int block = 0;
  double accuracy = 0.0;  // fraction of the block's windows CCA classified correctly
  int n_windows = 0;
};

struct TrainReport {
  std::vector<BlockAccuracy> cca_accuracy_per_block;
  double cca_accuracy = 0.0;         // 4-class window accuracy over all blocks, [0, 1]
  double brightness_accuracy = 0.0;  // cross-validated Acc at the chosen (K, σ), [0, 1]
  int n_components = 0;              // K
  double sigma = 0.0;
  double d_m = 0.0;
  double v_cons_px_s = 0.0;
  std::vector<core::GridCell> grid;
  Eigen::MatrixXd features_high;     // (n_high, 2) raw [ρ, α] (the Fig. 5a scatter)
  Eigen::MatrixXd features_low;      // (n_low, 2)
  int n_windows = 0;
  int n_feature_windows = 0;
};

struct TrainResult {
  CalibrationModel model;
  TrainReport report;
};

// trials: n_trials × (n_channels, n_samples) raw EEG from flicker onset (≥ latency + window);
// stimulus_indices: 0..7 (index = 2·class + (low ? 1 : 0), see brightness.hpp); blocks: the
// block of each trial, at least 2 distinct. Every bad input throws an error naming it.
TrainResult train(const std::vector<Eigen::MatrixXd>& trials, const std::vector<int>& stimulus_indices,
                  const std::vector<int>& blocks, const TrainParams& params = {});

// Keys: cca_accuracy, cca_accuracy_per_block, brightness_accuracy, K, sigma, d_m, v_cons, grid
// [{"K","sigma","acc"}], features {"high": [[rho, alpha], …], "low": […]}, n_windows,
// n_feature_windows.
nlohmann::json report_to_json(const TrainReport& report);

// Digest of the shapes, the IEEE-754 bits of every sample, the stimulus indices and the
// blocks: FNV-1a over 64-bit words, each pre-mixed by the SplitMix64 finaliser, then a final
// avalanche: "fnv1a64w:<16 hex digits>". Independent of host byte order.
std::string training_data_digest(const std::vector<Eigen::MatrixXd>& trials, const std::vector<int>& stimulus_indices,
                                 const std::vector<int>& blocks);

}  // namespace reach::calib
