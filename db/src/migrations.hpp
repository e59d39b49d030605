#pragma once
// The numbered migrations of each dialect: "0001_init.sql" → version 1, applied in version
// order. db/migrations/sqlite and db/migrations/postgresql hold the same numbers; each file
// makes the same change in its engine's SQL.
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "backend.hpp"

namespace reach::db::detail {

struct Migration {
  int version = 0;
  std::string name;
  std::string sql;
};

// {file name, SQL text} of db/migrations/<dialect>, generated at build time (embedded_migrations.cpp).
const std::vector<std::pair<std::string, std::string>>& embedded_migration_files(Dialect d);

// Parses and orders the files; throws db.migration_failed on a bad name or a repeated version.
std::vector<Migration> parse_migrations(const std::vector<std::pair<std::string, std::string>>& files);
std::vector<Migration> embedded_migrations(Dialect d);
std::vector<Migration> migrations_from_dir(const std::filesystem::path& dir);  // *.sql in dir
// The embedded ones, or those of options.migrations_dir when it is set.
std::vector<Migration> migrations_for(Dialect d, const StoreOptions& options);
inline int newest_version(const std::vector<Migration>& ms) { return ms.empty() ? 0 : ms.back().version; }

}  // namespace reach::db::detail
