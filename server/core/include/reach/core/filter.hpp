#pragma once
// IIR filter design and application as cascaded second-order sections (SOS).
// Design follows the bilinear-transform Butterworth of scipy.signal.butter and the
// notch of scipy.signal.iirnotch, so coefficients and outputs agree with scipy.
// Data convention everywhere: X is (n_channels, n_samples), filtering runs along samples.
// Every function refuses NaN/inf samples or coefficients with reach::InvalidArgument: a NaN
// would otherwise stay in a streaming filter's state and spoil every later chunk.
#include <complex>
#include <vector>

#include <Eigen/Core>

namespace reach::core {

// One section: H(z) = (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2).
struct Biquad {
  double b0 = 1, b1 = 0, b2 = 0;
  double a1 = 0, a2 = 0;
};
using Sos = std::vector<Biquad>;

enum class BandType { lowpass, highpass, bandpass, bandstop };

// Digital Butterworth of prototype order `order` (band-pass/stop: 2·order poles).
// f1_hz is the cut-off (low/high-pass) or lower edge; f2_hz the upper edge (band types).
// Edges must satisfy 0 < f1 (< f2) < srate_hz / 2.
Sos butterworth(int order, BandType type, double srate_hz, double f1_hz, double f2_hz = 0.0);
inline Sos butter_lowpass(int order, double cutoff_hz, double srate_hz) {
  return butterworth(order, BandType::lowpass, srate_hz, cutoff_hz);
}
inline Sos butter_highpass(int order, double cutoff_hz, double srate_hz) {
  return butterworth(order, BandType::highpass, srate_hz, cutoff_hz);
}
inline Sos butter_bandpass(int order, double low_hz, double high_hz, double srate_hz) {
  return butterworth(order, BandType::bandpass, srate_hz, low_hz, high_hz);
}

// Second-order IIR notch at f0_hz with quality factor q (-3 dB bandwidth f0/q).
Sos iir_notch(double f0_hz, double q, double srate_hz);

// Cascade of a then b.
Sos cascade(Sos a, const Sos& b);

// H(e^{j 2π f / fs}).
std::complex<double> frequency_response(const Sos& sos, double f_hz, double srate_hz);

// Causal filtering with zero initial state (scipy.signal.sosfilt). X: (n_channels, n_samples).
Eigen::MatrixXd sosfilt(const Sos& sos, const Eigen::MatrixXd& x);

// Steady-state initial conditions for a unit step (scipy.signal.sosfilt_zi): (n_sections, 2).
Eigen::MatrixX2d sosfilt_zi(const Sos& sos);

// Default edge padding of sosfiltfilt: 3 × (2·n_sections + 1 − first-order sections).
int default_padlen(const Sos& sos);

// Zero-phase forward-backward filtering with odd edge extension, as
// scipy.signal.sosfiltfilt(sos, x, padtype='odd', padlen=padlen). padlen < 0: the default.
// Requires n_samples > padlen.
Eigen::MatrixXd sosfiltfilt(const Sos& sos, const Eigen::MatrixXd& x, int padlen = -1);

// sosfiltfilt without the final copy, for loops over many trials: filters x into `padded`
// (its storage reused when the shape repeats) and returns the edge padding e; the result is
// padded.middleCols(e, x.cols()).
int sosfiltfilt_padded(const Sos& sos, const Eigen::MatrixXd& x, Eigen::MatrixXd& padded, int padlen = -1);

// Causal filter that carries its state between chunks, for the online path: filtering a
// stream in chunks gives exactly the output of filtering it in one piece.
class StreamingFilter {
public:
  StreamingFilter(Sos sos, int n_channels);

  // in: (n_channels, n) → out: (n_channels, n). out may not alias in.
  void process(const Eigen::MatrixXd& in, Eigen::MatrixXd& out);
  Eigen::MatrixXd process(const Eigen::MatrixXd& in);

  // Sets the state to the steady state of a constant input equal to `first` (n_channels),
  // which suppresses the start-up transient of a DC offset (as sosfilt_zi · x[0]).
  void prime(const Eigen::VectorXd& first);
  void reset();  // zero state

  int n_channels() const { return n_channels_; }
  const Sos& sos() const { return sos_; }

private:
  Sos sos_;
  int n_channels_;
  Eigen::MatrixXd z_;  // (n_channels, 2 × n_sections): [z0, z1] of each section
};

}  // namespace reach::core
