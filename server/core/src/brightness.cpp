#include "reach/core/brightness.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <set>
#include <string>

#include "reach/core/cca.hpp"
#include "reach/core/errors.hpp"
#include "reach/core/filter.hpp"
#include "reach/core/online.hpp"

namespace reach::core {

const char* to_string(EpochFilter f) { return f == EpochFilter::causal ? "causal" : "zero_phase"; }

EpochFilter epoch_filter_from_string(const std::string& text) {
  if (text == "causal") return EpochFilter::causal;
  if (text == "zero_phase") return EpochFilter::zero_phase;
  throw InvalidArgument("epoch_filter", "\"" + text + "\"", "\"causal\" or \"zero_phase\"");
}

OnlineDecoderParams online_params(const FeatureParams& p, int n_channels) {
  OnlineDecoderParams o;
  o.frequencies_hz = p.frequencies_hz;
  o.n_harmonics = p.n_harmonics;
  o.srate_hz = p.srate_hz;
  o.n_channels = n_channels;
  o.window_s = p.window_s;
  o.bandpass_order = p.bandpass_order;
  o.bandpass_low_hz = p.bandpass_low_hz;
  o.bandpass_high_hz = p.bandpass_high_hz;
  o.notch_hz = p.notch_hz;
  o.notch_q = p.notch_q;
  return o;
}
namespace {

void check_labels(const Eigen::MatrixXd& features, const std::vector<bool>& is_high) {
  if (features.cols() != 2)
    throw InvalidArgument("features.n_features", std::to_string(features.cols()), "2 ([rho, alpha])");
  if (static_cast<std::size_t>(features.rows()) != is_high.size())
    throw InvalidArgument("is_high.size", std::to_string(is_high.size()),
                          "one label per feature row (" + std::to_string(features.rows()) + ")");
}

Eigen::MatrixXd select_rows(const Eigen::MatrixXd& x, const std::vector<Eigen::Index>& rows) {
  Eigen::MatrixXd out(static_cast<Eigen::Index>(rows.size()), x.cols());
  for (std::size_t i = 0; i < rows.size(); ++i) out.row(static_cast<Eigen::Index>(i)) = x.row(rows[i]);
  return out;
}

// Fits one brightness class, naming the class (and fold) in every error.
GaussianMixture fit_class(const Eigen::MatrixXd& z, const GmmParams& params, const std::string& what) {
  const Eigen::Index need = static_cast<Eigen::Index>(params.n_components) * (z.cols() + 1);
  if (z.rows() < need)
    throw InvalidArgument(what + " windows", std::to_string(z.rows()),
                          ">= " + std::to_string(need) + " to fit K = " + std::to_string(params.n_components) +
                              " components (K·3 for 2-D full covariances); record more trials or lower K");
  GaussianMixture g(params);
  try {
    g.fit(z);
  } catch (const NumericalError& e) {
    throw NumericalError(what + " windows: " + e.what());
  }
  return g;
}

BrightnessModel fit_model(const Eigen::MatrixXd& features, const std::vector<bool>& is_high, const GmmParams& gmm,
                          const std::string& context) {
  check_labels(features, is_high);
  if (!features.allFinite()) {
    for (Eigen::Index i = 0; i < features.rows(); ++i)
      if (!features.row(i).allFinite())
        throw InvalidArgument("features", "non-finite value (NaN or inf) in window " + std::to_string(i),
                              "finite [rho, alpha]");
  }
  std::vector<Eigen::Index> hi, lo;
  for (std::size_t i = 0; i < is_high.size(); ++i) (is_high[i] ? hi : lo).push_back(static_cast<Eigen::Index>(i));
  Standardiser s;
  try {
    s = Standardiser::fit(features);
  } catch (const NumericalError& e) {
    throw NumericalError(context + e.what());
  }
  const Eigen::MatrixXd z = s.apply(features);
  GaussianMixture h = fit_class(select_rows(z, hi), gmm, context + "high-brightness");
  GaussianMixture l = fit_class(select_rows(z, lo), gmm, context + "low-brightness");
  return BrightnessModel::from_parts(std::move(s), std::move(h), std::move(l));
}

}  // namespace

Standardiser Standardiser::fit(const Eigen::MatrixXd& x) {
  if (x.rows() < 2) throw InvalidArgument("x.n_samples", std::to_string(x.rows()), ">= 2 to standardise");
  Standardiser s;
  s.mean = x.colwise().mean();
  s.scale = ((x.rowwise() - s.mean).array().square().colwise().sum() / static_cast<double>(x.rows())).sqrt();
  for (Eigen::Index j = 0; j < x.cols(); ++j)
    if (!(s.scale(j) > 0.0) || !std::isfinite(s.scale(j)))
      throw NumericalError("degenerate covariance: feature " + std::to_string(j) +
                           " has no spread over the training windows (standard deviation " +
                           detail::to_text(s.scale(j)) + ")");
  return s;
}

Eigen::MatrixXd Standardiser::apply(const Eigen::MatrixXd& x) const {
  if (x.cols() != mean.size()) throw InvalidArgument("x.n_features", std::to_string(x.cols()), std::to_string(mean.size()));
  return (x.rowwise() - mean).array().rowwise() / scale.array();
}

BrightnessModel::BrightnessModel(GmmParams gmm) : gmm_params_(gmm), high_(gmm), low_(gmm) {}

BrightnessModel BrightnessModel::from_parts(Standardiser standardiser, GaussianMixture high, GaussianMixture low) {
  if (!high.fitted() || !low.fitted()) throw InvalidArgument("high/low", "unfitted GMM", "fitted GMMs");
  if (high.n_features() != 2 || low.n_features() != 2 || standardiser.mean.size() != 2 || standardiser.scale.size() != 2)
    throw InvalidArgument("n_features", std::to_string(high.n_features()), "2 ([rho, alpha])");
  if (!(standardiser.scale.array() > 0.0).all() || !standardiser.mean.allFinite() || !standardiser.scale.allFinite())
    throw InvalidArgument("standardiser.scale", "not positive and finite", "finite scales > 0");
  BrightnessModel m(high.params());
  m.standardiser_ = std::move(standardiser);
  m.high_ = std::move(high);
  m.low_ = std::move(low);
  return m;
}

void BrightnessModel::fit(const Eigen::MatrixXd& features, const std::vector<bool>& is_high) {
  *this = fit_model(features, is_high, gmm_params_, "");
}

Eigen::VectorXd BrightnessModel::posterior_difference(const Eigen::MatrixXd& features) const {
  if (!fitted()) throw Error("core.not_fitted", "BrightnessModel used before fit()");
  const Eigen::MatrixXd z = standardiser_.apply(features);
  const Eigen::VectorXd gap = high_.log_likelihood(z) - low_.log_likelihood(z);
  // (p_h − p_l)/(p_h + p_l) = tanh((log p_h − log p_l)/2): no overflow for any gap.
  return (0.5 * gap.array()).tanh();
}

double BrightnessModel::posterior_difference(double rho, double alpha) const {
  Eigen::MatrixXd f(1, 2);
  f << rho, alpha;
  return posterior_difference(f)(0);
}

GridResult grid_search(const Eigen::MatrixXd& features, const std::vector<bool>& is_high, const std::vector<int>& blocks,
                       const GridParams& params) {
  check_labels(features, is_high);
  if (blocks.size() != is_high.size())
    throw InvalidArgument("blocks.size", std::to_string(blocks.size()),
                          "one block per feature row (" + std::to_string(is_high.size()) + ")");
  if (params.n_components.empty()) throw InvalidArgument("n_components", "empty", "at least one K");
  if (params.sigmas.empty()) throw InvalidArgument("sigmas", "empty", "at least one sigma");
  for (const double s : params.sigmas) require_within("sigmas", s, -0.999999, 0.999999);
  const std::set<int> distinct(blocks.begin(), blocks.end());
  if (distinct.size() < 2)
    throw InvalidArgument("blocks", std::to_string(distinct.size()) + " distinct block(s) with usable windows",
                          "at least 2 blocks for leave-one-block-out folds");
  GridResult out;
  out.n_folds = static_cast<int>(distinct.size());
  const std::size_t n_sigma = params.sigmas.size();
  for (const int k : params.n_components) {
    GmmParams gmm = params.gmm;
    gmm.n_components = k;
    std::vector<double> acc_sum(n_sigma, 0.0);
    for (const int b : distinct) {
      std::vector<Eigen::Index> train, test;
      for (std::size_t i = 0; i < blocks.size(); ++i) (blocks[i] == b ? test : train).push_back(static_cast<Eigen::Index>(i));
      std::vector<bool> train_high, test_high;
      for (const auto i : train) train_high.push_back(is_high[static_cast<std::size_t>(i)]);
      for (const auto i : test) test_high.push_back(is_high[static_cast<std::size_t>(i)]);
      const BrightnessModel m =
          fit_model(select_rows(features, train), train_high, gmm, "fold without block " + std::to_string(b) + ": ");
      const Eigen::VectorXd d = m.posterior_difference(select_rows(features, test));
      for (std::size_t s = 0; s < n_sigma; ++s) {
        int correct = 0;
        for (Eigen::Index i = 0; i < d.size(); ++i)
          correct += BrightnessModel::label_high(d(i), params.sigmas[s]) == test_high[static_cast<std::size_t>(i)];
        acc_sum[s] += static_cast<double>(correct) / static_cast<double>(d.size());
      }
    }
    for (std::size_t s = 0; s < n_sigma; ++s)
      out.cells.push_back({k, params.sigmas[s], acc_sum[s] / static_cast<double>(distinct.size())});
  }
  // Equal counts give bit-equal means; the margin only absorbs summation order.
  constexpr double kTie = 1e-12;
  const GridCell* best = nullptr;
  for (const auto& c : out.cells) {
    if (!best || c.accuracy > best->accuracy + kTie) {
      best = &c;
      continue;
    }
    if (c.accuracy < best->accuracy - kTie) continue;
    const bool better = c.n_components < best->n_components ||
                        (c.n_components == best->n_components &&
                         (std::abs(c.sigma) < std::abs(best->sigma) ||
                          (std::abs(c.sigma) == std::abs(best->sigma) && c.sigma < best->sigma)));
    if (better) best = &c;
  }
  out.n_components = best->n_components;
  out.sigma = best->sigma;
  out.accuracy = best->accuracy;
  return out;
}

int windows_per_trial(int n_samples, const FeatureParams& p) {
  const auto win_n = std::lround(p.window_s * p.srate_hz);
  int count = 0;
  for (int k = 0;; ++k) {
    const double start_s = k * p.step_s;
    if (start_s + p.window_s > p.trial_s + 1e-9) break;
    const auto first = std::lround(p.lead_s * p.srate_hz) + std::lround((p.latency_s + start_s) * p.srate_hz);
    if (first + win_n > n_samples) break;
    ++count;
  }
  return count;
}

namespace {

// The trials and parameters extract_features can use; returns the trials' channel count.
Eigen::Index check_feature_inputs(const std::vector<Eigen::MatrixXd>& trials, const std::vector<int>& stimulus_indices,
                                  const std::vector<int>& blocks, const FeatureParams& p) {
  if (trials.empty()) throw InvalidArgument("trials", "empty", "at least one calibration trial");
  if (stimulus_indices.size() != trials.size())
    throw InvalidArgument("stimulus_indices.size", std::to_string(stimulus_indices.size()),
                          "one per trial (" + std::to_string(trials.size()) + ")");
  if (blocks.size() != trials.size())
    throw InvalidArgument("blocks.size", std::to_string(blocks.size()), "one per trial (" + std::to_string(trials.size()) + ")");
  require_within("window_s", p.window_s, 0.5, 4.0);
  if (!(p.step_s > 0.0 && std::isfinite(p.step_s))) throw InvalidArgument("step_s", detail::to_text(p.step_s), "> 0 s");
  if (!(p.latency_s >= 0.0 && std::isfinite(p.latency_s)))
    throw InvalidArgument("latency_s", detail::to_text(p.latency_s), ">= 0 s");
  if (!(p.lead_s >= 0.0 && std::isfinite(p.lead_s))) throw InvalidArgument("lead_s", detail::to_text(p.lead_s), ">= 0 s");
  if (!(p.trial_s >= p.window_s && std::isfinite(p.trial_s)))
    throw InvalidArgument("trial_s", detail::to_text(p.trial_s), ">= window_s = " + detail::to_text(p.window_s));
  const int n_classes = static_cast<int>(p.frequencies_hz.size());
  if (n_classes < 2) throw InvalidArgument("frequencies_hz", std::to_string(n_classes) + " frequencies", ">= 2");
  const Eigen::Index n_channels = trials.front().rows();
  for (std::size_t t = 0; t < trials.size(); ++t) {
    const std::string name = "trials[" + std::to_string(t) + "]";
    require_within(("stimulus_indices[" + std::to_string(t) + "]").c_str(), stimulus_indices[t], 0, 2 * n_classes - 1);
    if (trials[t].rows() != n_channels || n_channels < 1)
      throw InvalidArgument(name + ".n_channels", std::to_string(trials[t].rows()), std::to_string(n_channels));
    for (Eigen::Index s = 0; s < trials[t].cols(); ++s)
      for (Eigen::Index c = 0; c < n_channels; ++c)
        if (!std::isfinite(trials[t](c, s)))
          throw InvalidArgument(name, std::string(std::isnan(trials[t](c, s)) ? "NaN" : "inf") + " at channel " +
                                          std::to_string(c) + ", sample " + std::to_string(s),
                                "finite samples (a recording with NaNs cannot train a model)");
    if (windows_per_trial(static_cast<int>(trials[t].cols()), p) < 1)
      throw InvalidArgument(name + ".n_samples", std::to_string(trials[t].cols()),
                            "enough samples for one window of " + detail::to_text(p.window_s) + " s after the " +
                                detail::to_text(p.lead_s) + " s lead and the " + detail::to_text(p.latency_s) +
                                " s latency");
  }
  return n_channels;
}

}  // namespace

FeatureSet extract_features(const std::vector<Eigen::MatrixXd>& trials, const std::vector<int>& stimulus_indices,
                            const std::vector<int>& blocks, const FeatureParams& p) {
  const Eigen::Index n_channels = check_feature_inputs(trials, stimulus_indices, blocks, p);
  // The same filter design (and checks) as the online path.
  const Sos sos = online_preprocessing(online_params(p, static_cast<int>(n_channels)));
  const auto win_n = static_cast<Eigen::Index>(std::lround(p.window_s * p.srate_hz));
  const CcaReferenceSet refs(p.frequencies_hz, p.n_harmonics, static_cast<int>(win_n), p.srate_hz);

  FeatureSet out;
  Eigen::MatrixXd window(n_channels, win_n);
  Eigen::MatrixXd padded;  // one buffer for every trial's filtering (fresh pages cost more than the filter)
  StreamingFilter causal(sos, static_cast<int>(n_channels));
  const Eigen::Index lead_n = std::lround(p.lead_s * p.srate_hz);
  for (std::size_t t = 0; t < trials.size(); ++t) {
    int edge = 0;  // padding columns before the trial's first sample in `padded`
    if (p.epoch_filter == EpochFilter::zero_phase) {
      edge = sosfiltfilt_padded(sos, trials[t], padded);
    } else {
      causal.reset();
      causal.prime(trials[t].col(0));  // as OnlineDecoder::push does with its first chunk
      padded.resize(n_channels, trials[t].cols());
      causal.process(trials[t], padded);
    }
    edge += static_cast<int>(lead_n);  // from here on, column 0 of `filtered` is flicker onset
    const auto filtered = padded.middleCols(edge, trials[t].cols() - lead_n);
    const int n_win = windows_per_trial(static_cast<int>(trials[t].cols()), p);
    const int cls = stimulus_class(stimulus_indices[t]);
    // The windows overlap: score them from shared block sums, aligned to the first window.
    const Eigen::Index first = std::lround(p.latency_s * p.srate_hz);
    const CcaSegmentSums segment(refs, padded, edge + first);
    for (int k = 0; k < n_win; ++k) {
      const double start_s = k * p.step_s;
      const Eigen::Index from = std::lround((p.latency_s + start_s) * p.srate_hz);
      const CcaSums sums = segment.window(edge + from, win_n);  // time: the sample index in `padded`
      std::optional<Eigen::VectorXd> fast = refs.correlations(sums, static_cast<long>(edge + from));
      if (!fast) window = filtered.middleCols(from, win_n);  // ill-conditioned: the QR of the samples
      const Eigen::VectorXd rho = fast ? std::move(*fast) : refs.correlations(window);
      WindowFeature w;
      w.trial = static_cast<int>(t);
      w.block = blocks[t];
      w.class_index = cls;
      w.high = stimulus_is_high(stimulus_indices[t]);
      Eigen::Index pred;
      rho.maxCoeff(&pred);
      w.predicted = static_cast<int>(pred);
      w.start_s = start_s;
      w.rho = rho(cls);
      w.alpha = refs.mean_psd(sums, cls);
      out.windows.push_back(w);
    }
  }
  return out;
}

Eigen::MatrixXd FeatureSet::features() const {
  std::vector<Eigen::Index> keep;
  for (std::size_t i = 0; i < windows.size(); ++i)
    if (windows[i].correct()) keep.push_back(static_cast<Eigen::Index>(i));
  Eigen::MatrixXd f(static_cast<Eigen::Index>(keep.size()), 2);
  for (std::size_t r = 0; r < keep.size(); ++r) {
    const auto& w = windows[static_cast<std::size_t>(keep[r])];
    f(static_cast<Eigen::Index>(r), 0) = w.rho;
    f(static_cast<Eigen::Index>(r), 1) = w.alpha;
  }
  return f;
}

std::vector<bool> FeatureSet::is_high() const {
  std::vector<bool> out;
  for (const auto& w : windows)
    if (w.correct()) out.push_back(w.high);
  return out;
}

std::vector<int> FeatureSet::blocks() const {
  std::vector<int> out;
  for (const auto& w : windows)
    if (w.correct()) out.push_back(w.block);
  return out;
}

}  // namespace reach::core
