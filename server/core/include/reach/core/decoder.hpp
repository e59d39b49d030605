#pragma once
// SSVEP decoders with the estimator shape of MetaBCI / scikit-learn: hyper-parameters in a
// struct given to the constructor, fit(trials, labels), scores(window), predict(window).
// A trial or window is (n_channels, n_samples), already pre-processed (band-pass and notch);
// labels are class indices into the decoder's frequency list.
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "reach/core/cca.hpp"

namespace reach::core {

class Decoder {
public:
  virtual ~Decoder() = default;
  // trials: n_trials × (n_channels, n_samples); labels: n_trials class indices.
  virtual void fit(const std::vector<Eigen::MatrixXd>& trials, const std::vector<int>& labels) = 0;
  // One score per class, larger is more likely. window: (n_channels, n_samples).
  virtual Eigen::VectorXd scores(const Eigen::MatrixXd& window) const = 0;
  int predict(const Eigen::MatrixXd& window) const;
  virtual int n_classes() const = 0;
  virtual bool needs_training() const = 0;
  virtual std::string name() const = 0;
};

// Checks the common preconditions of fit(): equal sizes, labels in range, every trial of
// one shape, at least `min_per_class` trials of each class. Returns n_channels.
int check_training_set(const std::vector<Eigen::MatrixXd>& trials, const std::vector<int>& labels, int n_classes,
                       int min_per_class);

struct CcaParams {
  std::vector<double> frequencies_hz;  // one per class
  int n_harmonics = 5;                 // N_h, harmonics of each reference
  double srate_hz = 512.0;
  bool allow_aliased_harmonics = false;  // see cca_reference
};

// Standard CCA (Lin et al. 2006): ρ_i against sine/cosine references; no training.
class CcaDecoder final : public Decoder {
public:
  explicit CcaDecoder(CcaParams params);
  void fit(const std::vector<Eigen::MatrixXd>& trials, const std::vector<int>& labels) override;
  Eigen::VectorXd scores(const Eigen::MatrixXd& window) const override;  // ρ_i ∈ [0, 1]
  int n_classes() const override { return static_cast<int>(params_.frequencies_hz.size()); }
  bool needs_training() const override { return false; }
  std::string name() const override { return "cca"; }
  const CcaParams& params() const { return params_; }

private:
  const CcaReferenceSet& references(int n_samples) const;
  CcaParams params_;
  mutable std::mutex cache_mutex_;
  mutable std::vector<std::unique_ptr<CcaReferenceSet>> cache_;  // one per window length seen
};

}  // namespace reach::core
