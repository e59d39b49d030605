#pragma once
// Typed errors of SSVEP Reach. Every error carries a stable dotted code
// ("<area>.<reason>") that the service maps to its wire errors, and a message
// that names what was wrong: the parameter, the value it got, what is allowed.
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>

namespace reach {

class Error : public std::runtime_error {
public:
  Error(std::string code, const std::string& message)
      : std::runtime_error(message), code_(std::move(code)) {}
  const std::string& code() const noexcept { return code_; }

private:
  std::string code_;
};

// A caller passed a value outside what a function accepts.
class InvalidArgument : public Error {
public:
  InvalidArgument(std::string_view param, std::string_view got, std::string_view allowed);
  const std::string& param() const noexcept { return param_; }
  // The same complaint about the same value under the name the caller knows it by (a library
  // option as the command-line flag that set it).
  InvalidArgument renamed(std::string_view param) const { return InvalidArgument(param, got_, allowed_); }

protected:
  InvalidArgument(std::string code, std::string_view param, std::string_view got, std::string_view allowed);

private:
  std::string param_, got_, allowed_;
};

// The command line itself is wrong: an unknown flag, a flag without its value, two outputs on
// one file. param() names the flag.
class UsageError : public InvalidArgument {
public:
  UsageError(std::string_view param, std::string_view got, std::string_view allowed)
      : InvalidArgument("cli.usage", param, got, allowed) {}
};

// A file or data set is missing, truncated, or not of the expected shape.
class DataError : public Error {
public:
  DataError(std::string_view reason, const std::string& message)
      : Error("data." + std::string(reason), message) {}
};

// Numerical failure (singular matrix, no convergence) on otherwise valid input.
class NumericalError : public Error {
public:
  explicit NumericalError(const std::string& message) : Error("core.numerical", message) {}
};

namespace detail {
template <class T> std::string to_text(const T& v) {
  std::ostringstream os;
  os << v;
  return os.str();
}
}  // namespace detail

// Named limit checks at the API edge, in the spirit of ur_rtde's verifyValueIsWithin.
template <class T> void require_within(std::string_view param, T value, T lo, T hi) {
  if (!(value >= lo && value <= hi)) {
    // Appended piece by piece: GCC 12 warns, wrongly (-Wrestrict), on "[" + std::string here.
    std::string allowed = "[";
    allowed.append(detail::to_text(lo)).append(", ").append(detail::to_text(hi)).append("]");
    throw InvalidArgument(param, detail::to_text(value), allowed);
  }
}
template <class T> void require_positive(std::string_view param, T value) {
  if (!(value > T(0))) throw InvalidArgument(param, detail::to_text(value), "> 0");
}
inline void require(bool ok, std::string_view param, const std::string& got, std::string_view allowed) {
  if (!ok) throw InvalidArgument(param, got, allowed);
}

}  // namespace reach
