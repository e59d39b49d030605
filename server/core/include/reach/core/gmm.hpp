#pragma once
// Gaussian mixture with full covariances fitted by EM (the brightness model's), the estimator of
// scikit-learn's GaussianMixture: k-means++ seeding then k-means for the start, several
// restarts keeping the best lower bound, covariance regularised on its diagonal, EM stopped
// when the mean log-likelihood gains less than tol. Deterministic: one portable RNG, no
// std:: distributions, no threads — the same data and seed give the same model bit for bit.
#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace reach::core {

// SplitMix64 (Steele, Lea, Flood 2014): tiny, portable, and the same sequence on every
// platform and standard library.
class PortableRng {
public:
  explicit PortableRng(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next_u64();
  double uniform();                     // [0, 1), 53 random bits
  std::uint64_t below(std::uint64_t n);  // [0, n), n > 0
  double normal();                      // standard normal (Box–Muller, one value per call)

private:
  std::uint64_t state_;
};

struct GmmParams {
  int n_components = 1;       // K
  double tol = 1e-3;          // EM stops when the mean log-likelihood gains less than this
  int max_iter = 100;         // EM iterations per start
  int n_init = 5;             // starts from different k-means++ seeds; the best lower bound wins
  double reg_covar = 1e-6;    // added to every covariance's diagonal
  int kmeans_max_iter = 300;  // Lloyd iterations of the start
  std::uint64_t seed = 0;
};

class GaussianMixture {
public:
  explicit GaussianMixture(GmmParams params = {});
  // A fitted model from its parameters (e.g. read back from a file). weights: (K), summing
  // to 1; means: (K, n_features); covariances: K × (n_features, n_features), positive definite.
  static GaussianMixture from_parameters(Eigen::VectorXd weights, Eigen::MatrixXd means,
                                         std::vector<Eigen::MatrixXd> covariances, GmmParams params = {});

  // x: (n_samples, n_features), finite, at least K·(n_features + 1) samples spanning all
  // n_features dimensions. Throws InvalidArgument / NumericalError naming the problem.
  void fit(const Eigen::MatrixXd& x);

  Eigen::VectorXd log_likelihood(const Eigen::MatrixXd& x) const;  // (n_samples): log p(x_i)
  double score(const Eigen::MatrixXd& x) const;                     // mean log p(x_i)

  bool fitted() const { return weights_.size() > 0; }
  int n_components() const { return static_cast<int>(weights_.size()); }
  int n_features() const { return static_cast<int>(means_.cols()); }
  const Eigen::VectorXd& weights() const { return weights_; }
  const Eigen::MatrixXd& means() const { return means_; }
  const std::vector<Eigen::MatrixXd>& covariances() const { return covariances_; }
  const GmmParams& params() const { return params_; }
  int n_iter() const { return n_iter_; }         // EM iterations of the winning start
  bool converged() const { return converged_; }  // of the winning start
  double lower_bound() const { return lower_bound_; }

private:
  void factorise();  // Cholesky factors and log-determinants of covariances_
  Eigen::MatrixXd weighted_log_prob(const Eigen::MatrixXd& x) const;  // (n, K)

  GmmParams params_;
  Eigen::VectorXd weights_;
  Eigen::MatrixXd means_;
  std::vector<Eigen::MatrixXd> covariances_;
  std::vector<Eigen::MatrixXd> chol_;  // lower Cholesky factor of each covariance
  Eigen::VectorXd half_log_det_;       // Σ log diag(L_k)
  int n_iter_ = 0;
  bool converged_ = false;
  double lower_bound_ = 0.0;
};

}  // namespace reach::core
