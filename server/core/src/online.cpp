#include "reach/core/online.hpp"

#include <cmath>
#include <string>

#include "reach/core/errors.hpp"

namespace reach::core {

Sos online_preprocessing(const OnlineDecoderParams& p) {
  // Checked here under the parameters' own names (the designs would name theirs: f2_hz, q…).
  if (!(p.srate_hz > 0.0 && std::isfinite(p.srate_hz)))
    throw InvalidArgument("srate_hz", detail::to_text(p.srate_hz), "a finite rate > 0 Hz");
  require_within("bandpass_order", p.bandpass_order, 1, 32);
  const double nyquist = p.srate_hz / 2.0;
  const std::string below_nyquist = "< Nyquist = " + detail::to_text(nyquist) + " Hz";
  if (!(p.bandpass_low_hz > 0.0 && p.bandpass_low_hz < nyquist))
    throw InvalidArgument("bandpass_low_hz", detail::to_text(p.bandpass_low_hz) + " Hz", "> 0 and " + below_nyquist);
  if (!(p.bandpass_high_hz > p.bandpass_low_hz && p.bandpass_high_hz < nyquist))
    throw InvalidArgument("bandpass_high_hz", detail::to_text(p.bandpass_high_hz) + " Hz",
                          "> bandpass_low_hz = " + detail::to_text(p.bandpass_low_hz) + " Hz and " + below_nyquist);
  // NaN must not slip through the "<= 0 disables" rule and silently drop the notch.
  if (std::isnan(p.notch_hz) || p.notch_hz >= nyquist)
    throw InvalidArgument("notch_hz", detail::to_text(p.notch_hz) + " Hz", below_nyquist + " (<= 0 disables the notch)");
  if (p.notch_hz > 0.0 && !(p.notch_q > 0.0 && std::isfinite(p.notch_q)))
    throw InvalidArgument("notch_q", detail::to_text(p.notch_q), "a finite quality factor > 0");
  Sos sos = butter_bandpass(p.bandpass_order, p.bandpass_low_hz, p.bandpass_high_hz, p.srate_hz);
  if (p.notch_hz > 0.0) sos = cascade(std::move(sos), iir_notch(p.notch_hz, p.notch_q, p.srate_hz));
  return sos;
}

namespace {
Eigen::Index window_samples_of(const OnlineDecoderParams& p) {
  require_within("window_s", p.window_s, 0.1, 10.0);
  return static_cast<Eigen::Index>(std::lround(p.window_s * p.srate_hz));
}
}  // namespace

OnlineDecoder::OnlineDecoder(OnlineDecoderParams params)
    : params_(std::move(params)),
      filter_(online_preprocessing(params_), params_.n_channels),
      refs_(params_.frequencies_hz, params_.n_harmonics, static_cast<int>(window_samples_of(params_)), params_.srate_hz),
      window_n_(window_samples_of(params_)),
      ring_(Eigen::MatrixXd::Zero(params_.n_channels, window_n_)),
      window_(params_.n_channels, window_n_) {}

void OnlineDecoder::reset() {
  filter_.reset();
  ring_.setZero();
  head_ = 0;
  seen_ = 0;
}

void OnlineDecoder::push(const Eigen::MatrixXd& chunk) {
  if (chunk.rows() != params_.n_channels)
    throw InvalidArgument("chunk.n_channels", std::to_string(chunk.rows()), std::to_string(params_.n_channels));
  if (chunk.cols() == 0) return;
  if (!chunk.allFinite()) throw InvalidArgument("chunk", "non-finite samples (NaN or inf)", "finite samples");
  if (seen_ == 0) filter_.prime(chunk.col(0));
  filter_.process(chunk, filtered_);
  // Keep only the newest window_n samples of the chunk.
  Eigen::Index n = filtered_.cols(), from = 0;
  if (n > window_n_) from = n - window_n_, n = window_n_;
  const Eigen::Index first = std::min(n, window_n_ - head_);
  ring_.middleCols(head_, first) = filtered_.middleCols(from, first);
  if (n > first) ring_.leftCols(n - first) = filtered_.middleCols(from + first, n - first);
  head_ = (head_ + n) % window_n_;
  seen_ += chunk.cols();
}

Decision OnlineDecoder::decide() const {
  if (!ready())
    throw Error("core.not_ready", "online decoder has " + std::to_string(seen_) + " samples, needs a window of " +
                                      std::to_string(window_n_));
  const Eigen::Index tail = window_n_ - head_;  // oldest samples start at head_
  window_.leftCols(tail) = ring_.rightCols(tail);
  window_.rightCols(head_) = ring_.leftCols(head_);
  Decision d;
  d.rho = refs_.correlations(window_);
  Eigen::Index best = 0;
  d.rho.maxCoeff(&best);
  d.class_index = static_cast<int>(best);
  d.alpha = refs_.mean_psd(window_, d.class_index);
  d.end_sample = seen_;
  return d;
}

}  // namespace reach::core
