#include "reach/core/decoder.hpp"

#include <string>

#include "reach/core/errors.hpp"

namespace reach::core {

int Decoder::predict(const Eigen::MatrixXd& window) const {
  const Eigen::VectorXd s = scores(window);
  Eigen::Index best = 0;
  s.maxCoeff(&best);
  return static_cast<int>(best);
}

int check_training_set(const std::vector<Eigen::MatrixXd>& trials, const std::vector<int>& labels, int n_classes,
                       int min_per_class) {
  if (trials.size() != labels.size())
    throw InvalidArgument("labels.size", std::to_string(labels.size()), "trials.size = " + std::to_string(trials.size()));
  if (trials.empty()) throw InvalidArgument("trials", "empty", "at least one trial per class");
  if (trials[0].rows() < 1 || trials[0].cols() < 2)
    throw InvalidArgument("trials[0].shape", std::to_string(trials[0].rows()) + " x " + std::to_string(trials[0].cols()),
                          "at least 1 channel and 2 samples");
  std::vector<int> count(static_cast<std::size_t>(n_classes), 0);
  for (std::size_t i = 0; i < trials.size(); ++i) {
    if (labels[i] < 0 || labels[i] >= n_classes)
      throw InvalidArgument("labels[" + std::to_string(i) + "]", std::to_string(labels[i]),
                            "a class index in [0, " + std::to_string(n_classes - 1) + "]");
    if (trials[i].rows() != trials[0].rows() || trials[i].cols() != trials[0].cols())
      throw InvalidArgument("trials[" + std::to_string(i) + "].shape",
                            std::to_string(trials[i].rows()) + " x " + std::to_string(trials[i].cols()),
                            "the shape of trials[0], " + std::to_string(trials[0].rows()) + " x " +
                                std::to_string(trials[0].cols()));
    if (!trials[i].allFinite())
      throw InvalidArgument("trials[" + std::to_string(i) + "]", "non-finite values (NaN or inf)", "finite samples");
    ++count[static_cast<std::size_t>(labels[i])];
  }
  for (int k = 0; k < n_classes; ++k)
    if (count[static_cast<std::size_t>(k)] < min_per_class)
      throw InvalidArgument("trials of class " + std::to_string(k), std::to_string(count[static_cast<std::size_t>(k)]),
                            "at least " + std::to_string(min_per_class));
  return static_cast<int>(trials[0].rows());
}

CcaDecoder::CcaDecoder(CcaParams params) : params_(std::move(params)) {
  if (params_.frequencies_hz.size() < 2)
    throw InvalidArgument("frequencies_hz.size", std::to_string(params_.frequencies_hz.size()), ">= 2 classes");
  require_positive("srate_hz", params_.srate_hz);
  // Validates frequencies against Nyquist early, with a short dummy window.
  for (double f : params_.frequencies_hz)
    (void)cca_reference(f, params_.n_harmonics, 2, params_.srate_hz, 0, params_.allow_aliased_harmonics);
}

void CcaDecoder::fit(const std::vector<Eigen::MatrixXd>& trials, const std::vector<int>& labels) {
  if (!trials.empty()) check_training_set(trials, labels, n_classes(), 0);
}

const CcaReferenceSet& CcaDecoder::references(int n_samples) const {
  std::lock_guard lock(cache_mutex_);
  for (const auto& r : cache_)
    if (r->n_samples() == n_samples) return *r;
  cache_.push_back(std::make_unique<CcaReferenceSet>(params_.frequencies_hz, params_.n_harmonics, n_samples,
                                                     params_.srate_hz, params_.allow_aliased_harmonics));
  return *cache_.back();
}

Eigen::VectorXd CcaDecoder::scores(const Eigen::MatrixXd& window) const {
  return references(static_cast<int>(window.cols())).correlations(window);
}

}  // namespace reach::core
