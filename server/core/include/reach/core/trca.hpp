#pragma once
// Task-related component analysis (Nakanishi et al. 2018). Per class, a spatial filter w_k
// maximises the covariance between trials (generalised eigenproblem S w = λ Q w), and the
// class template is the trial average. A window scores r_k = corr(wᵀX, wᵀT_k);
// the ensemble variant stacks every class's filter, W = [w_1 … w_K], and correlates
// vec(WᵀX) with vec(WᵀT_k). It needs stimulation phase-locked to the trial onset: with
// free-running stimulation (a random phase per trial) the class templates average out.
// Filter-bank TRCA/eTRCA (Nakanishi's FB variant): make_fb_trca in fbcca.hpp.
#include <string>
#include <vector>

#include "reach/core/decoder.hpp"

namespace reach::core {

struct TrcaParams {
  int n_classes = 0;
  bool ensemble = false;  // eTRCA
};

class TrcaDecoder final : public Decoder {
public:
  explicit TrcaDecoder(TrcaParams params);
  // Needs at least 2 trials per class, all of one shape. Each w_k is the top generalised
  // eigenvector of (S_k, Q_k), S_k = Σ_{i≠j} X̃_i X̃_jᵀ over the class's trials with their
  // channel means removed, Q_k the covariance of those trials concatenated; it is scaled so
  // that wᵀ Q_k w = 1 (unit-variance output) and its sign fixed (largest weight positive).
  // A flat or duplicated channel is tolerated (Q_k is inverted on its range only); all
  // channels flat throws NumericalError. On failure the decoder keeps its previous state.
  void fit(const std::vector<Eigen::MatrixXd>& trials, const std::vector<int>& labels) override;
  // r_k ∈ [−1, 1]; each filtered component is centred before the correlation. Throws
  // Error "core.not_fitted" before fit, InvalidArgument on a window of another shape.
  Eigen::VectorXd scores(const Eigen::MatrixXd& window) const override;
  int n_classes() const override { return params_.n_classes; }
  bool needs_training() const override { return true; }
  std::string name() const override { return params_.ensemble ? "etrca" : "trca"; }

  const Eigen::MatrixXd& spatial_filters() const { return filters_; }     // (n_channels, n_classes)
  const std::vector<Eigen::MatrixXd>& templates() const { return templates_; }  // n_classes × (n_channels, n_samples)

private:
  TrcaParams params_;
  Eigen::MatrixXd filters_;
  std::vector<Eigen::MatrixXd> templates_;
  std::vector<Eigen::MatrixXd> projected_;  // per class: centred w_kᵀT_k (or WᵀT_k, ensemble)
  std::vector<double> projected_norms_;
};

}  // namespace reach::core
