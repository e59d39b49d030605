#pragma once
// Canonical correlation analysis between an EEG window and sinusoidal references
// (paper eq. 1–2, method.md §4), computed stably: centre, QR of both, singular values
// of Q_xᵀ Q_y. Reference sets are built once per (frequencies, harmonics, window, rate).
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

// Orthonormal basis of the centred column space of Aᵀ: A is (vars, n_samples) →
// Q (n_samples, rank). The building block of the stable CCA.
Eigen::MatrixXd centred_orthonormal_basis(const Eigen::MatrixXd& a);

// The sinusoidal references of a set of stimulus frequencies, with their orthonormal
// bases precomputed, so that scoring a window costs one QR of the window and one product.
class CcaReferenceSet {
public:
  CcaReferenceSet(std::vector<double> frequencies_hz, int n_harmonics, int n_samples, double srate_hz,
                  bool allow_aliasing = false);

  // ρ_i for every frequency i. X: (n_channels, n_samples) with n_samples() columns.
  Eigen::VectorXd correlations(const Eigen::MatrixXd& x) const;

  // Mean over channels of the one-sided periodogram of X at frequency i (method.md §4),
  // from the fundamental's stored sine and cosine rows.
  double mean_psd(const Eigen::MatrixXd& x, int frequency_index) const;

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
};

}  // namespace reach::core
