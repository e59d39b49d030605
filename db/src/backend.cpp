#include "backend.hpp"

#include <regex>

namespace reach::db {

std::string redacted_target(const std::string& target) {
  if (!is_postgresql_target(target)) return target;
  const std::size_t auth = target.find("://") + 3;
  const std::size_t end = std::min(target.find_first_of("/?", auth), target.size());
  std::string out = target;
  const std::size_t at = target.rfind('@', end);
  if (at != std::string::npos && at >= auth) {
    const std::size_t colon = target.find(':', auth);
    if (colon < at) out = target.substr(0, colon + 1) + "***" + target.substr(at);
  }
  static const std::regex password_param(R"(([?&]password=)[^&]*)");
  return std::regex_replace(out, password_param, "$1***");
}

bool is_postgresql_target(std::string_view target) {
  return target.starts_with("postgresql://") || target.starts_with("postgres://");
}

}  // namespace reach::db

namespace reach::db::detail {

const char* dialect_name(Dialect d) { return d == Dialect::postgresql ? "postgresql" : "sqlite"; }

nlohmann::json Statement::json(int col) const {
  if (is_null(col)) return nullptr;
  try {
    return nlohmann::json::parse(text(col));
  } catch (const nlohmann::json::exception& e) {
    throw DbError("sql", op_ + ": column " + std::to_string(col) + " is not JSON: " + e.what());
  }
}

}  // namespace reach::db::detail
