#pragma once
// Filter-bank decoders (Chen et al. 2015): the window is split into sub-bands, a base
// decoder scores each, and the sub-band scores are combined with weights k^(−a) + b.
// FBCCA is this wrapper around CcaDecoder; FB-TRCA/eTRCA around TrcaDecoder.
#include <functional>
#include <memory>
#include <utility>
#include <vector>

#include "reach/core/decoder.hpp"
#include "reach/core/filter.hpp"

namespace reach::core {

struct FilterBankParams {
  int n_subbands = 5;
  double weight_a = 1.25;   // w_k = k^(−a) + b, k = 1..n_subbands
  double weight_b = 0.25;
  // Sub-band k (1-based) passes [k · first_low_hz, high_hz] (Chen's design M3: 8 Hz steps, 88 Hz).
  double first_low_hz = 8.0;
  double high_hz = 88.0;     // clamped to 0.45 · srate_hz when the rate is low
  int order = 4;             // Butterworth band-pass prototype order of each sub-band
  // Combine w_k · s_k² (Chen's FBCCA) or w_k · s_k (Nakanishi's FB-TRCA).
  bool square_scores = true;
};

// Sub-band filters and their weights, zero-phase applied to windows.
class FilterBank {
public:
  FilterBank(const FilterBankParams& params, double srate_hz);
  int size() const { return static_cast<int>(bands_.size()); }
  const std::vector<std::pair<double, double>>& bands_hz() const { return bands_; }
  const std::vector<double>& weights() const { return weights_; }
  // Sub-band k of X: (n_channels, n_samples), zero-phase (sosfiltfilt).
  Eigen::MatrixXd apply(int k, const Eigen::MatrixXd& x) const;

private:
  std::vector<std::pair<double, double>> bands_;
  std::vector<Sos> sos_;
  std::vector<double> weights_;
};

class FilterBankDecoder final : public Decoder {
public:
  using Factory = std::function<std::unique_ptr<Decoder>()>;
  // make_base builds one (unfitted) base decoder; it is called once per sub-band, and again
  // at every fit() of a trained base.
  FilterBankDecoder(Factory make_base, FilterBankParams params, double srate_hz);
  // Checks the training set first (sizes, labels, shapes), then fits fresh bases on the
  // sub-band trials and swaps them in: a failed fit leaves the decoder as it was.
  void fit(const std::vector<Eigen::MatrixXd>& trials, const std::vector<int>& labels) override;
  Eigen::VectorXd scores(const Eigen::MatrixXd& window) const override;
  int n_classes() const override { return bases_.front()->n_classes(); }
  bool needs_training() const override { return bases_.front()->needs_training(); }
  std::string name() const override { return "fb-" + bases_.front()->name(); }
  const FilterBank& bank() const { return bank_; }

private:
  Factory make_base_;
  FilterBankParams params_;
  FilterBank bank_;
  std::vector<std::unique_ptr<Decoder>> bases_;  // one per sub-band
};

// FBCCA with Chen's defaults.
std::unique_ptr<FilterBankDecoder> make_fbcca(const CcaParams& cca, const FilterBankParams& bank = {});

// Chen's sub-bands and weights with Nakanishi's combination Σ w_k · r_k (square_scores = false):
// the default bank of FB-TRCA / FB-eTRCA.
inline FilterBankParams fb_trca_bank() {
  FilterBankParams p;
  p.square_scores = false;
  return p;
}

// FB-TRCA (ensemble = false) or FB-eTRCA (Nakanishi et al. 2018): a TrcaDecoder on every
// sub-band. Use square_scores = false: TRCA scores are signed correlations, and squaring
// would turn an anti-correlated template into evidence for its class.
std::unique_ptr<Decoder> make_fb_trca(int n_classes, bool ensemble, double srate_hz,
                                      FilterBankParams bank = fb_trca_bank());

}  // namespace reach::core
