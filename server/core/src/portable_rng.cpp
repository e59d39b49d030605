// PortableRng (declared in gmm.hpp, where the GMM's starts draw from it).
#include "reach/core/gmm.hpp"

#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>

#include "reach/core/errors.hpp"

namespace reach::core {

std::uint64_t PortableRng::next_u64() {
  std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

double PortableRng::uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }

std::uint64_t PortableRng::below(std::uint64_t n) {
  if (n == 0) throw InvalidArgument("n", "0", "> 0");
  // Rejection keeps it unbiased and still platform-independent.
  const std::uint64_t limit = std::numeric_limits<std::uint64_t>::max() - std::numeric_limits<std::uint64_t>::max() % n;
  std::uint64_t r;
  do r = next_u64();
  while (r >= limit);
  return r % n;
}

double PortableRng::normal() {
  const double u1 = 1.0 - uniform();  // (0, 1]: log stays finite
  const double u2 = uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

}  // namespace reach::core
