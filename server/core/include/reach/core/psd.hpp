#pragma once
// Power spectral density at an exact frequency (paper eq. 3): the one-sided
// periodogram with a rectangular window, power per Hz, no bin rounding and no detrending:
//   P(f) = 2 · |Σ_n x[n] · e^(−j2πfn/F_s)|² / (F_s · N_s).
#include <Eigen/Core>

namespace reach::core {

// x: (n_samples). f_hz in [0, srate_hz/2]. At f = 0 and f = Nyquist the one-sided factor 2
// is dropped, as scipy.signal.periodogram does for those bins.
double periodogram_at(const Eigen::Ref<const Eigen::VectorXd>& x, double f_hz, double srate_hz);

// Mean over channels of periodogram_at. X: (n_channels, n_samples).
double mean_psd_at(const Eigen::MatrixXd& x, double f_hz, double srate_hz);

}  // namespace reach::core
