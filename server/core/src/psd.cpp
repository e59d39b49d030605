#include "reach/core/psd.hpp"

#include <cmath>
#include <numbers>
#include <string>

#include "reach/core/errors.hpp"

namespace reach::core {

double periodogram_at(const Eigen::Ref<const Eigen::VectorXd>& x, double f_hz, double srate_hz) {
  if (!(srate_hz > 0.0 && std::isfinite(srate_hz)))
    throw InvalidArgument("srate_hz", detail::to_text(srate_hz), "a finite rate > 0 Hz");
  require_within("f_hz", f_hz, 0.0, srate_hz / 2.0);
  const Eigen::Index n = x.size();
  if (n < 1) throw InvalidArgument("x.n_samples", "0", ">= 1");
  if (!x.allFinite()) throw InvalidArgument("x", "non-finite samples (NaN or inf)", "finite samples");
  // Exact sin/cos per sample: no recurrence drift, the window lengths here are short.
  const double w = 2.0 * std::numbers::pi * f_hz / srate_hz;
  double re = 0.0, im = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double arg = w * static_cast<double>(i);
    re += x(i) * std::cos(arg);
    im -= x(i) * std::sin(arg);
  }
  const bool edge_bin = f_hz == 0.0 || f_hz == srate_hz / 2.0;
  return (edge_bin ? 1.0 : 2.0) * (re * re + im * im) / (srate_hz * static_cast<double>(n));
}

double mean_psd_at(const Eigen::MatrixXd& x, double f_hz, double srate_hz) {
  if (x.rows() < 1) throw InvalidArgument("x.n_channels", "0", ">= 1");
  double sum = 0.0;
  for (Eigen::Index c = 0; c < x.rows(); ++c) sum += periodogram_at(x.row(c).transpose(), f_hz, srate_hz);
  return sum / static_cast<double>(x.rows());
}

}  // namespace reach::core
