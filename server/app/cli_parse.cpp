#include "cli_parse.hpp"

#include <charconv>
#include <cmath>
#include <sstream>

#include "reach/core/errors.hpp"

namespace reach::app {

std::vector<std::string> split_list(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, sep);)
    if (!item.empty()) out.push_back(item);
  return out;
}

double parse_number(const std::string& option, const std::string& s, const std::string& allowed) {
  double v = 0.0;
  const char* end = s.data() + s.size();
  const auto [ptr, ec] = std::from_chars(s.data(), end, v);
  if (s.empty() || ec != std::errc() || ptr != end || !std::isfinite(v)) throw InvalidArgument(option, "'" + s + "'", allowed);
  return v;
}

int parse_integer(const std::string& option, const std::string& s) {
  const double v = parse_number(option, s, "an integer");
  if (v != std::floor(v) || std::abs(v) > 1e9) throw InvalidArgument(option, "'" + s + "'", "an integer");
  return static_cast<int>(v);
}

std::vector<double> parse_number_list(const std::string& option, const std::string& s, const std::string& allowed,
                                      std::size_t min_count) {
  std::vector<double> out;
  for (const std::string& item : split_list(s)) out.push_back(parse_number(option, item, allowed));
  if (out.size() < min_count || s.empty() || s.back() == ',' || s.front() == ',')
    throw InvalidArgument(option, "'" + s + "'", allowed);
  return out;
}

}  // namespace reach::app
