#include "reach/core/fbcca.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "reach/core/errors.hpp"
#include "reach/core/trca.hpp"

namespace reach::core {

FilterBank::FilterBank(const FilterBankParams& p, double srate_hz) {
  require_within("n_subbands", p.n_subbands, 1, 16);
  require_positive("first_low_hz", p.first_low_hz);
  const double high = std::min(p.high_hz, 0.45 * srate_hz);
  for (int k = 1; k <= p.n_subbands; ++k) {
    const double low = k * p.first_low_hz;
    if (!(low < high))
      throw InvalidArgument("n_subbands", std::to_string(p.n_subbands),
                            "sub-bands whose lower edge k·" + detail::to_text(p.first_low_hz) + " Hz stays below " +
                                detail::to_text(high) + " Hz");
    bands_.emplace_back(low, high);
    sos_.push_back(butter_bandpass(p.order, low, high, srate_hz));
    weights_.push_back(std::pow(static_cast<double>(k), -p.weight_a) + p.weight_b);
  }
}

Eigen::MatrixXd FilterBank::apply(int k, const Eigen::MatrixXd& x) const {
  return sosfiltfilt(sos_.at(static_cast<std::size_t>(k)), x);
}

namespace {

std::unique_ptr<Decoder> make_checked(const FilterBankDecoder::Factory& make_base) {
  std::unique_ptr<Decoder> d = make_base();
  if (!d) throw InvalidArgument("make_base", "a factory returning null", "a factory returning a decoder");
  return d;
}

}  // namespace

FilterBankDecoder::FilterBankDecoder(Factory make_base, FilterBankParams params, double srate_hz)
    : make_base_(std::move(make_base)), params_(params), bank_(params, srate_hz) {
  if (!make_base_) throw InvalidArgument("make_base", "empty", "a factory of base decoders");
  for (int k = 0; k < bank_.size(); ++k) bases_.push_back(make_checked(make_base_));
}

void FilterBankDecoder::fit(const std::vector<Eigen::MatrixXd>& trials, const std::vector<int>& labels) {
  if (!needs_training()) {
    if (!trials.empty()) check_training_set(trials, labels, n_classes(), 0);
    return;
  }
  // Validate before filtering, so a bad set is reported by its own parameter names (and
  // not, say, as a too-short input of the sub-band filter).
  check_training_set(trials, labels, n_classes(), 0);
  std::vector<std::unique_ptr<Decoder>> fitted;
  fitted.reserve(bases_.size());
  for (int k = 0; k < bank_.size(); ++k) {
    std::vector<Eigen::MatrixXd> sub;
    sub.reserve(trials.size());
    for (const auto& t : trials) sub.push_back(bank_.apply(k, t));
    fitted.push_back(make_checked(make_base_));
    fitted.back()->fit(sub, labels);
  }
  bases_ = std::move(fitted);
}

Eigen::VectorXd FilterBankDecoder::scores(const Eigen::MatrixXd& window) const {
  Eigen::VectorXd total = Eigen::VectorXd::Zero(n_classes());
  for (int k = 0; k < bank_.size(); ++k) {
    const Eigen::VectorXd s = bases_[static_cast<std::size_t>(k)]->scores(bank_.apply(k, window));
    const double w = bank_.weights()[static_cast<std::size_t>(k)];
    total += params_.square_scores ? Eigen::VectorXd(w * s.array().square()) : Eigen::VectorXd(w * s);
  }
  return total;
}

std::unique_ptr<FilterBankDecoder> make_fbcca(const CcaParams& cca, const FilterBankParams& bank) {
  return std::make_unique<FilterBankDecoder>([cca] { return std::make_unique<CcaDecoder>(cca); }, bank, cca.srate_hz);
}

std::unique_ptr<Decoder> make_fb_trca(int n_classes, bool ensemble, double srate_hz, FilterBankParams bank) {
  const TrcaParams tp{n_classes, ensemble};
  return std::make_unique<FilterBankDecoder>([tp] { return std::make_unique<TrcaDecoder>(tp); }, bank, srate_hz);
}

}  // namespace reach::core
