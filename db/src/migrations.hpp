#pragma once
// The numbered migrations: "0001_init.sql" → version 1. Applied in version order.
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace reach::db::detail {

struct Migration {
  int version = 0;
  std::string name;
  std::string sql;
};

// {file name, SQL text} of db/migrations, generated at build time (embedded_migrations.cpp).
const std::vector<std::pair<std::string, std::string>>& embedded_migration_files();

// Parses and orders the files; throws db.migration_failed on a bad name or a repeated version.
std::vector<Migration> parse_migrations(const std::vector<std::pair<std::string, std::string>>& files);
std::vector<Migration> embedded_migrations();
std::vector<Migration> migrations_from_dir(const std::filesystem::path& dir);  // *.sql in dir

}  // namespace reach::db::detail
