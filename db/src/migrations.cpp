#include "migrations.hpp"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <sstream>

#include "reach/db/store.hpp"

namespace reach::db::detail {

std::vector<Migration> parse_migrations(const std::vector<std::pair<std::string, std::string>>& files) {
  std::vector<Migration> out;
  for (const auto& [name, sql] : files) {
    std::size_t n = 0;
    while (n < name.size() && std::isdigit(static_cast<unsigned char>(name[n]))) ++n;
    if (n == 0 || n > 6 || name.size() < 4 || name.substr(name.size() - 4) != ".sql")
      throw DbError("migration_failed", "migration file " + name + ": the name must be NNNN_what.sql");
    const int version = std::stoi(name.substr(0, n));
    if (version < 1) throw DbError("migration_failed", "migration file " + name + ": versions start at 1");
    out.push_back({version, name, sql});
  }
  std::sort(out.begin(), out.end(), [](const Migration& a, const Migration& b) { return a.version < b.version; });
  for (std::size_t i = 1; i < out.size(); ++i)
    if (out[i].version == out[i - 1].version)
      throw DbError("migration_failed", "migrations " + out[i - 1].name + " and " + out[i].name +
                                            " have the same version " + std::to_string(out[i].version));
  return out;
}

std::vector<Migration> embedded_migrations(Dialect d) { return parse_migrations(embedded_migration_files(d)); }

std::vector<Migration> migrations_from_dir(const std::filesystem::path& dir) {
  std::vector<std::pair<std::string, std::string>> files;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    if (!e.is_regular_file() || e.path().extension() != ".sql") continue;
    std::ifstream in(e.path(), std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    files.emplace_back(e.path().filename().string(), ss.str());
  }
  if (ec) throw DbError("migration_failed", "migrations directory " + dir.string() + ": " + ec.message());
  return parse_migrations(files);
}

std::vector<Migration> migrations_for(Dialect d, const StoreOptions& options) {
  return options.migrations_dir.empty() ? embedded_migrations(d) : migrations_from_dir(options.migrations_dir);
}

}  // namespace reach::db::detail
