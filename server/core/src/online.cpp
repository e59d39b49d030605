#include "reach/core/online.hpp"

#include <algorithm>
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
      block_sums_(static_cast<std::size_t>(window_n_ / kBlock + 2)),
      block_id_(block_sums_.size(), -1),
      window_(params_.n_channels, window_n_) {}

void OnlineDecoder::reset() {
  filter_.reset();
  ring_.setZero();
  seen_ = 0;
  std::fill(block_id_.begin(), block_id_.end(), -1);
}

void OnlineDecoder::add_span(std::int64_t from, std::int64_t to, CcaSums& sums) const {
  // [from, to) lies in the ring; it wraps at most once.
  while (from < to) {
    const Eigen::Index col = static_cast<Eigen::Index>(from % window_n_);
    const Eigen::Index len = static_cast<Eigen::Index>(std::min<std::int64_t>(to - from, window_n_ - col));
    refs_.accumulate(ring_.middleCols(col, len), static_cast<long>(from), sums);
    from += len;
  }
}

void OnlineDecoder::push(const Eigen::MatrixXd& chunk) {
  if (chunk.rows() != params_.n_channels)
    throw InvalidArgument("chunk.n_channels", std::to_string(chunk.rows()), std::to_string(params_.n_channels));
  if (chunk.cols() == 0) return;
  // The filter refuses a chunk with NaN/inf before touching its state (one check, not two);
  // the prime only needs its first sample checked here, under the chunk's name.
  if (seen_ == 0) {
    if (!chunk.col(0).allFinite()) throw InvalidArgument("chunk", "non-finite samples (NaN or inf)", "finite samples");
    filter_.prime(chunk.col(0));
  }
  filter_.process(chunk, filtered_);
  // Keep only the newest window_n samples of the chunk, each at column (stream index mod window_n).
  const std::int64_t end = seen_ + chunk.cols();
  const Eigen::Index keep = std::min<Eigen::Index>(chunk.cols(), window_n_);
  for (std::int64_t t = end - keep; t < end;) {
    const Eigen::Index col = static_cast<Eigen::Index>(t % window_n_);
    const Eigen::Index len = static_cast<Eigen::Index>(std::min<std::int64_t>(end - t, window_n_ - col));
    ring_.middleCols(col, len) = filtered_.middleCols(static_cast<Eigen::Index>(t - seen_), len);
    t += len;
  }
  // The sums of every block completed by this chunk whose samples are all still in the ring
  // (a block may have begun in an earlier chunk: amplifiers send 32 samples at a time).
  const auto n_slots = static_cast<std::int64_t>(block_sums_.size());
  const std::int64_t oldest = std::max<std::int64_t>(0, end - window_n_);
  for (std::int64_t k = std::max(seen_ / kBlock, (oldest + kBlock - 1) / kBlock); (k + 1) * kBlock <= end; ++k) {
    const auto slot = static_cast<std::size_t>(k % n_slots);
    CcaSums& sums = block_sums_[slot];
    sums.reset(params_.n_channels, n_refs());
    add_span(k * kBlock, (k + 1) * kBlock, sums);
    block_id_[slot] = k;
  }
  seen_ = end;
}

CcaSums OnlineDecoder::window_sums() const {
  const std::int64_t from = seen_ - window_n_, to = seen_;
  const std::int64_t first_block = (from + kBlock - 1) / kBlock, end_block = to / kBlock;
  CcaSums sums;
  sums.reset(params_.n_channels, n_refs());
  if (first_block >= end_block) {  // a window shorter than two blocks
    add_span(from, to, sums);
    return sums;
  }
  add_span(from, first_block * kBlock, sums);
  const auto n_slots = static_cast<std::int64_t>(block_sums_.size());
  for (std::int64_t k = first_block; k < end_block; ++k) {
    const auto slot = static_cast<std::size_t>(k % n_slots);
    if (block_id_[slot] == k) {
      sums += block_sums_[slot];
      ++blocks_reused_;
    } else {
      add_span(k * kBlock, (k + 1) * kBlock, sums);
    }
  }
  add_span(end_block * kBlock, to, sums);
  return sums;
}

Decision OnlineDecoder::decide() const {
  if (!ready())
    throw Error("core.not_ready", "online decoder has " + std::to_string(seen_) + " samples, needs a window of " +
                                      std::to_string(window_n_));
  const std::int64_t start = seen_ - window_n_;
  Decision d;
  const CcaSums sums = window_sums();
  if (auto rho = refs_.correlations(sums, static_cast<long>(start))) {
    ++from_sums_;
    d.rho = std::move(*rho);
    Eigen::Index best = 0;
    d.rho.maxCoeff(&best);
    d.class_index = static_cast<int>(best);
    d.alpha = refs_.mean_psd(sums, d.class_index);
  } else {
    ++from_samples_;
    const Eigen::Index head = static_cast<Eigen::Index>(start % window_n_);  // oldest sample's column
    const Eigen::Index tail = window_n_ - head;
    window_.leftCols(tail) = ring_.rightCols(tail);
    window_.rightCols(head) = ring_.leftCols(head);
    d.rho = refs_.correlations(window_);
    Eigen::Index best = 0;
    d.rho.maxCoeff(&best);
    d.class_index = static_cast<int>(best);
    d.alpha = refs_.mean_psd(window_, d.class_index);
  }
  d.end_sample = seen_;
  return d;
}

}  // namespace reach::core
