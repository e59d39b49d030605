#include "reach/core/itr.hpp"

#include <cmath>

#include "reach/core/errors.hpp"

namespace reach::core {

double itr_bits_per_trial(int n, double p) {
  require_within("n_classes", n, 2, 1 << 20);
  require_within("accuracy", p, 0.0, 1.0);
  if (p <= 1.0 / n) return 0.0;
  double bits = std::log2(static_cast<double>(n)) + p * std::log2(p);
  if (p < 1.0) bits += (1.0 - p) * std::log2((1.0 - p) / (n - 1));
  return bits;
}

double itr_bits_per_min(int n, double p, double trial_s) {
  require_positive("trial_s", trial_s);
  return itr_bits_per_trial(n, p) * 60.0 / trial_s;
}

}  // namespace reach::core
