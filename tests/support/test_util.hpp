#pragma once
// Small helpers shared by the unit tests: a self-removing temporary directory, seeded
// Gaussian matrices, a synthetic SSVEP window, and the message of an expected reach::Error.
#include <cmath>
#include <exception>
#include <filesystem>
#include <functional>
#include <random>
#include <stdexcept>
#include <string>
#include <system_error>

#include <stdlib.h>  // mkdtemp

#include <Eigen/Core>
#include <gtest/gtest.h>

namespace reach::testing {

// A fresh directory under the system temp folder (name starting with `prefix`), removed with
// everything in it.
class TempDir {
public:
  explicit TempDir(const std::string& prefix = "reach_test") {
    std::string tmpl = (std::filesystem::temp_directory_path() / (prefix + "_XXXXXX")).string();
    if (mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

private:
  std::filesystem::path path_;
};

// (rows, cols) of independent N(0, 1) values from std::mt19937(seed), filled column by column.
inline Eigen::MatrixXd gaussian(int rows, int cols, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::MatrixXd x(rows, cols);
  for (Eigen::Index j = 0; j < x.cols(); ++j)
    for (Eigen::Index i = 0; i < x.rows(); ++i) x(i, j) = n(rng);
  return x;
}

// An SSVEP-like window of n samples from sample t0 at fs: each channel its own mix of the
// response at f and 2f (own phases), plus N(0, noise_sd²) noise.
inline Eigen::MatrixXd mixed_ssvep(double f, int channels, int n, double fs, double noise_sd, unsigned seed,
                                   long t0 = 0) {
  constexpr double kTwoPi = 6.283185307179586;
  Eigen::MatrixXd src(2, n);
  for (int i = 0; i < n; ++i) {
    src(0, i) = std::sin(kTwoPi * f * static_cast<double>(t0 + i) / fs + 0.3);
    src(1, i) = 0.5 * std::sin(kTwoPi * 2.0 * f * static_cast<double>(t0 + i) / fs + 1.1);
  }
  const Eigen::MatrixXd mix = gaussian(channels, 2, seed + 1000);
  return mix * src + noise_sd * gaussian(channels, n, seed);
}

// Runs f, expects a reach::Error of type E with the given code, returns its message.
template <class E>
inline std::string error_of(const std::function<void()>& f, const std::string& code) {
  try {
    f();
  } catch (const E& e) {
    EXPECT_EQ(e.code(), code) << e.what();
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "unexpected exception type: " << e.what();
    return {};
  }
  ADD_FAILURE() << "expected an exception with code " << code << ", none was thrown";
  return {};
}

}  // namespace reach::testing
