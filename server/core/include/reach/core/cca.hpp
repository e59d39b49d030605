#pragma once
// Canonical correlation analysis between an EEG window and sinusoidal references
// (paper eq. 1–2), computed stably: centre, QR of both, singular values
// of Q_xᵀ Q_y. Reference sets are built once per (frequencies, harmonics, window, rate).
#include <optional>
#include <vector>

#include <Eigen/Core>

namespace reach::core {

// Y_f: (2·n_harmonics, n_samples); rows 2(h−1), 2(h−1)+1 = sin, cos of 2π·h·f·t,
// t = (start_sample + n) / srate_hz, h = 1..n_harmonics. h·f must stay below Nyquist unless
// allow_aliasing: some published protocols (Lin 2007 on 256 Hz data, 7 harmonics of 21 Hz) use
// references past Nyquist, which alias to lower frequencies; reproducing them needs this.
Eigen::MatrixXd cca_reference(double f_hz, int n_harmonics, int n_samples, double srate_hz,
                              long start_sample = 0, bool allow_aliasing = false);

// All canonical correlations of X: (p, n_samples) and Y: (q, n_samples), descending,
// min(rank X, rank Y) of them. Rank-deficient inputs (a flat or duplicated channel) are handled.
Eigen::VectorXd canonical_correlations(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y);

// The largest canonical correlation ρ (0 when either side has rank 0).
double cca_correlation(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y);

// The largest eigenvalue of the symmetric a: (n, n), lower triangle read. Faster than a full
// eigensolver for the small matrices of CCA (Householder tridiagonalisation + Laguerre).
double largest_eigenvalue(const Eigen::Ref<const Eigen::MatrixXd>& a);

// Orthonormal basis of the centred column space of Aᵀ: A is (vars, n_samples) →
// Q (n_samples, rank). The building block of the stable CCA.
Eigen::MatrixXd centred_orthonormal_basis(const Eigen::MatrixXd& a);

// Sums over a span of samples from which a window's CCA and PSD follow without its samples:
// a window sliding in 0.5 s steps shares most of its samples with the previous one, so the
// sums of the blocks it shares are reused. The references are taken in absolute time (t =
// stream sample index / srate), which makes the sums of adjacent spans simply add.
struct CcaSums {
  Eigen::MatrixXd xy;  // (n_channels, n_freq·2·n_harmonics): Σ_t x(t) y(t)ᵀ, y at absolute t
  Eigen::MatrixXd xx;  // (n_channels, n_channels): Σ_t x(t) x(t)ᵀ
  Eigen::VectorXd x;   // (n_channels): Σ_t x(t)
  long n = 0;          // samples summed

  void reset(Eigen::Index n_channels, Eigen::Index n_refs);
  CcaSums& operator+=(const CcaSums& other);  // other must be of the same shape
};

// The sinusoidal references of a set of stimulus frequencies, with their orthonormal
// bases precomputed, so that scoring a window costs one QR of the window and one product.
class CcaReferenceSet {
public:
  CcaReferenceSet(std::vector<double> frequencies_hz, int n_harmonics, int n_samples, double srate_hz,
                  bool allow_aliasing = false);

  // ρ_i for every frequency i. X: (n_channels, n_samples) with n_samples() columns.
  Eigen::VectorXd correlations(const Eigen::MatrixXd& x) const;

  // Mean over channels of the one-sided periodogram of X at frequency i (the feature α),
  // from the fundamental's stored sine and cosine rows.
  double mean_psd(const Eigen::MatrixXd& x, int frequency_index) const;

  // Adds the span x: (n_channels, n), any n, whose first sample has stream index start_sample,
  // to sums (reset to the right shape first if it is empty). No finiteness check: the
  // streaming filter has refused non-finite samples before they get here.
  void accumulate(const Eigen::Ref<const Eigen::MatrixXd>& x, long start_sample, CcaSums& sums) const;

  // ρ_i of the window of n_samples() samples starting at start_sample whose sums these are,
  // from the Gram matrices (Cholesky instead of QR). Empty when X is too ill-conditioned for
  // that (cond > ~1e4: a flat, duplicated or near-dependent channel): squaring the condition
  // number would then cost accuracy, and the caller scores the samples with correlations(x).
  std::optional<Eigen::VectorXd> correlations(const CcaSums& sums, long start_sample) const;

  // mean_psd of the same window, from its sums.
  double mean_psd(const CcaSums& sums, int frequency_index) const;

  // Samples per block of accumulate(): its references are stored for one block.
  static constexpr int kBlockSamples = 64;

  const std::vector<double>& frequencies_hz() const { return frequencies_hz_; }
  int n_harmonics() const { return n_harmonics_; }
  int n_samples() const { return n_samples_; }
  double srate_hz() const { return srate_hz_; }

private:
  std::vector<double> frequencies_hz_;
  int n_harmonics_;
  int n_samples_;
  double srate_hz_;
  Eigen::MatrixXd q_all_;      // (n_samples, n_freq · 2·n_harmonics): stacked reference bases
  Eigen::RowVectorXd q_col_sums_;  // 1ᵀ q_all_: zero but for rounding
  Eigen::MatrixXd fundamental_;  // (2·n_freq, n_samples): sin, cos of each fundamental
  // The sums path (accumulate / correlations(sums)):
  Eigen::MatrixXd block_refs_;   // (n_freq·2·n_harmonics, kBlockSamples): y(τ), τ = 0..63 samples
  Eigen::VectorXd window_ref_sums_;  // (n_freq·2·n_harmonics): Σ_τ y(τ) over one window
  Eigen::MatrixXd ref_whiten_;   // (2·n_harmonics, n_freq·2·n_harmonics): R_i⁻¹ of each centred window reference
  std::vector<double> cycles_per_sample_;  // f_i / srate, per frequency

  // cos and sin of 2π·h·f_i·t/srate for every frequency and harmonic at stream sample t.
  void phases(long t, Eigen::VectorXd& c, Eigen::VectorXd& s) const;
};

// The block sums of one recorded segment x: (n_channels, n_samples) in blocks of
// kBlockSamples from sample `origin`, so that each window of a sliding pass over it costs its
// partial end blocks and a few additions instead of its whole product. refs and x must
// outlive it. Time is the sample index in x.
class CcaSegmentSums {
public:
  CcaSegmentSums(const CcaReferenceSet& refs, const Eigen::MatrixXd& x, Eigen::Index origin = 0);

  // The sums of x.middleCols(start, n).
  CcaSums window(Eigen::Index start, Eigen::Index n) const;

private:
  const CcaReferenceSet& refs_;
  const Eigen::MatrixXd& x_;
  Eigen::Index origin_;
  std::vector<CcaSums> blocks_;  // block k: samples [origin + k·B, origin + (k+1)·B)
};

}  // namespace reach::core
