#pragma once
// The brightness model (paper eq. 4–8): features φ = [ρ, α] of calibration
// windows, one GMM per brightness, posteriors with equal priors, the posterior difference d,
// the label d > σ, and the grid search over (K, σ) with leave-one-block-out folds.
//
// Stimulus index (0..7) of a calibration trial: index = 2·class_index + (low ? 1 : 0), with
// class_index 0..3 = up 7 Hz, right 8 Hz, down 9 Hz, left 12 Hz (the order of
// FeatureParams::frequencies_hz). So 0 = 7 Hz high, 1 = 7 Hz low, …, 7 = 12 Hz low.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "reach/core/gmm.hpp"
#include "reach/core/online.hpp"

namespace reach::core {

constexpr int kStimulusCount = 8;
inline int stimulus_index(int class_index, bool low) { return 2 * class_index + (low ? 1 : 0); }
inline int stimulus_class(int stimulus) { return stimulus / 2; }
inline bool stimulus_is_high(int stimulus) { return stimulus % 2 == 0; }

// Per-feature affine standardisation with the training set's mean and standard deviation
// (population, ddof = 0).
struct Standardiser {
  Eigen::RowVectorXd mean;  // (n_features)
  Eigen::RowVectorXd scale; // (n_features), > 0
  static Standardiser fit(const Eigen::MatrixXd& x);  // x: (n_samples, n_features)
  Eigen::MatrixXd apply(const Eigen::MatrixXd& x) const;
};

// Two GMMs on standardised features; posterior difference d ∈ [−1, 1] (eq. 6–7).
class BrightnessModel {
public:
  explicit BrightnessModel(GmmParams gmm = {});  // gmm.n_components is K
  static BrightnessModel from_parts(Standardiser standardiser, GaussianMixture high, GaussianMixture low);

  // features: (n_windows, 2) raw [ρ, α]; is_high: n_windows brightness labels. The
  // standardiser is fitted on all given windows, each GMM on the windows of its class.
  void fit(const Eigen::MatrixXd& features, const std::vector<bool>& is_high);

  // d = P(T_h|φ) − P(T_l|φ) with P(T_h) = P(T_l) = ½, per row of raw features (n, 2) → (n).
  // Computed as tanh((log p_h − log p_l)/2), stable for any log-likelihood gap.
  Eigen::VectorXd posterior_difference(const Eigen::MatrixXd& features) const;
  double posterior_difference(double rho, double alpha) const;
  // Eq. 8: high if d > σ.
  static bool label_high(double d, double sigma) { return d > sigma; }

  bool fitted() const { return high_.fitted() && low_.fitted(); }
  int n_components() const { return high_.n_components(); }
  const Standardiser& standardiser() const { return standardiser_; }
  const GaussianMixture& high() const { return high_; }
  const GaussianMixture& low() const { return low_; }

private:
  GmmParams gmm_params_;
  Standardiser standardiser_;
  GaussianMixture high_, low_;
};

struct GridParams {
  std::vector<int> n_components{1, 2, 3, 4};  // K values
  // σ values; default −0.5, −0.4, …, 0.5 (each i/10 exactly as i/10.0).
  std::vector<double> sigmas{-0.5, -0.4, -0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3, 0.4, 0.5};
  GmmParams gmm{};  // n_components is overridden by each K
};

struct GridCell {
  int n_components;  // K
  double sigma;
  double accuracy;   // mean over folds of the held-out block's fraction of correct labels
};

struct GridResult {
  std::vector<GridCell> cells;  // K-major, σ in the order given
  int n_components = 0;         // chosen K
  double sigma = 0.0;           // chosen σ
  double accuracy = 0.0;        // Acc at the chosen cell
  int n_folds = 0;
};

// Leave-one-block-out grid search: for each held-out block b, fit a BrightnessModel on the
// windows of the other blocks and label b's windows at every σ; Acc(K, σ) = mean over folds.
// Ties go to the smaller K, then to the σ closest to 0, then to the smaller σ.
// features: (n_windows, 2) raw; is_high, blocks: n_windows each; at least 2 distinct blocks.
GridResult grid_search(const Eigen::MatrixXd& features, const std::vector<bool>& is_high, const std::vector<int>& blocks,
                       const GridParams& params = {});

// How calibration epochs are filtered before their windows are scored.
//   causal     — the online decoder's filter, run forward over each trial from `lead_s` before
//                flicker onset (primed with the first sample, as online), so the model is
//                trained on the features it will see live. The default.
//   zero_phase — the method's offline filtering: sosfiltfilt of each epoch with edge padding.
// Measured on virtual subjects 1–5: zero-phase windows have ρ about 0.018 higher than the same
// windows filtered causally, which moves every online d by −0.1 to −0.2 (see the README).
enum class EpochFilter { causal, zero_phase };
const char* to_string(EpochFilter f);
EpochFilter epoch_filter_from_string(const std::string& text);  // throws InvalidArgument

// Feature extraction from calibration trials: filtered epochs cut into windows, each scored
// by CCA and the PSD at the predicted frequency.
struct FeatureParams {
  std::vector<double> frequencies_hz{7.0, 8.0, 9.0, 12.0};  // class_index 0..3
  int n_harmonics = 5;          // N_h
  double srate_hz = 512.0;      // F_s
  double window_s = 1.0;        // d, 0.5–4 s
  double step_s = 0.5;          // sliding-window step
  double latency_s = 0.14;      // visual latency: a window at t uses samples from t + latency
  double trial_s = 7.0;         // flicker duration; windows stay inside [0, trial_s] of stimulus time
  int bandpass_order = 4;       // Butterworth prototype order (8 poles)
  double bandpass_low_hz = 5.0;
  double bandpass_high_hz = 60.0;
  double notch_hz = 50.0;       // ≤ 0 disables the notch
  double notch_q = 35.0;
  EpochFilter epoch_filter = EpochFilter::causal;
  double lead_s = 0.0;          // each trial starts this long before flicker onset (filter
                                // warm-up only: no window uses it), >= 0
};

// The online decoder that computes the same features from a live stream of n_channels.
OnlineDecoderParams online_params(const FeatureParams& p, int n_channels);

struct WindowFeature {
  int trial = 0;          // index into the given trials
  int block = 0;
  int class_index = 0;    // true class 0..3
  bool high = true;       // true brightness
  int predicted = 0;      // argmax ρ_i
  double start_s = 0.0;   // window start in stimulus time (without the latency)
  double rho = 0.0;       // ρ at the true frequency (offline rule)
  double alpha = 0.0;     // mean PSD at the true frequency, (signal units)² / Hz
  bool correct() const { return predicted == class_index; }
};

struct FeatureSet {
  std::vector<WindowFeature> windows;  // every window of every trial, correct or not
  // Only correctly classified windows give a feature (a wrong class says nothing of brightness):
  Eigen::MatrixXd features() const;    // (n_correct, 2) [ρ, α]
  std::vector<bool> is_high() const;   // n_correct
  std::vector<int> blocks() const;     // n_correct
};

// Sliding windows per trial: starts lead + latency + k·step for k = 0, 1, … while the window
// ends within both trial_s of stimulus time and the recorded samples. Each trial (lead
// included) is filtered (band-pass + notch) as params.epoch_filter says before windowing.
// trials: n_trials × (n_channels, n_samples), starting lead_s before flicker onset;
// stimulus_indices 0..7; blocks: any integers naming the block of each trial.
FeatureSet extract_features(const std::vector<Eigen::MatrixXd>& trials, const std::vector<int>& stimulus_indices,
                            const std::vector<int>& blocks, const FeatureParams& params = {});

int windows_per_trial(int n_samples, const FeatureParams& params);

}  // namespace reach::core
