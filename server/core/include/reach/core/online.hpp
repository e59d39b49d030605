#pragma once
// The online decision step as the session loop runs it: raw chunks are
// filtered causally with state carried between chunks; every step (0.5 s) the latest window
// is scored by CCA against every stimulus frequency and the mean PSD α is taken at the
// predicted frequency, giving the features [ρ, α] the brightness model needs.
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "reach/core/cca.hpp"
#include "reach/core/filter.hpp"

namespace reach::core {

struct OnlineDecoderParams {
  std::vector<double> frequencies_hz{7.0, 8.0, 9.0, 12.0};  // classes 1..4: up, right, down, left
  int n_harmonics = 5;
  double srate_hz = 512.0;
  int n_channels = 9;
  double window_s = 1.0;             // d, 0.5–4 s
  int bandpass_order = 4;            // Butterworth prototype order (8 poles)
  double bandpass_low_hz = 5.0;
  double bandpass_high_hz = 60.0;
  double notch_hz = 50.0;            // ≤ 0 disables the notch
  double notch_q = 35.0;
};

struct Decision {
  int class_index = -1;        // argmax ρ
  Eigen::VectorXd rho;         // (n_frequencies) canonical correlations
  double alpha = 0.0;          // mean PSD at the predicted frequency, (signal units)² / Hz
  std::int64_t end_sample = 0; // one past the last sample of the window, in stream samples
};

class OnlineDecoder {
public:
  explicit OnlineDecoder(OnlineDecoderParams params);

  // chunk: (n_channels, n) raw samples, the next n of the stream. The first chunk primes the
  // filter state with its first sample (no start-up step from a DC offset).
  void push(const Eigen::MatrixXd& chunk);
  bool ready() const { return seen_ >= window_n_; }
  // Scores the latest window; throws Error("core.not_ready") before a full window arrived.
  Decision decide() const;

  std::int64_t samples_seen() const { return seen_; }
  int window_samples() const { return static_cast<int>(window_n_); }
  const OnlineDecoderParams& params() const { return params_; }
  void reset();

  // Windows scored from block sums (CcaReferenceSet::correlations(sums)), and windows that
  // fell back to the QR of their samples (ill-conditioned EEG), since construction.
  std::int64_t windows_from_sums() const { return from_sums_; }
  std::int64_t windows_from_samples() const { return from_samples_; }
  // Whole blocks a window took from the cache of block sums (the rest it summed afresh).
  std::int64_t blocks_reused() const { return blocks_reused_; }

private:
  static constexpr Eigen::Index kBlock = CcaReferenceSet::kBlockSamples;

  // The window's sums: the cached sums of its whole blocks and the partial blocks at its ends.
  CcaSums window_sums() const;
  void add_span(std::int64_t from, std::int64_t to, CcaSums& sums) const;  // from the ring
  Eigen::Index n_refs() const { return static_cast<Eigen::Index>(params_.frequencies_hz.size()) * 2 * params_.n_harmonics; }

  OnlineDecoderParams params_;
  StreamingFilter filter_;
  CcaReferenceSet refs_;
  Eigen::Index window_n_;
  Eigen::MatrixXd ring_;        // (n_channels, window_n) filtered samples; sample s at column s mod window_n
  std::int64_t seen_ = 0;
  Eigen::MatrixXd filtered_;    // scratch for one chunk
  // Sums of the stream's blocks [k·kBlock, (k+1)·kBlock) still in the ring: block k in slot
  // k mod size, block_id_ says which block a slot holds (−1: none).
  std::vector<CcaSums> block_sums_;
  std::vector<std::int64_t> block_id_;
  mutable Eigen::MatrixXd window_;  // scratch: the latest window in time order (fallback path)
  mutable std::int64_t from_sums_ = 0, from_samples_ = 0, blocks_reused_ = 0;
};

Sos online_preprocessing(const OnlineDecoderParams& params);

}  // namespace reach::core
