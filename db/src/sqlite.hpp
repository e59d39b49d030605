#pragma once
// RAII over the SQLite C API (private to reach_db: sqlite3.h stays out of the public headers).
#include <sqlite3.h>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "reach/db/store.hpp"

namespace reach::db::detail {

// The DbError reason for an SQLite result code: constraint, unwritable, busy or sql.
std::string reason_for(int rc);
// DbError("<reason>", "<op>: <sqlite message>").
[[noreturn]] void fail(sqlite3* db, int rc, std::string_view op);

class Connection {
public:
  Connection() = default;
  explicit Connection(const std::string& path);  // read-write, create; throws db.open_failed
  ~Connection();
  Connection(Connection&& o) noexcept : db_(o.db_) { o.db_ = nullptr; }
  Connection& operator=(Connection&&) = delete;
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  sqlite3* get() const { return db_; }
  // Runs every statement of `sql` (prepared one at a time); op names it in errors.
  void exec(std::string_view sql, std::string_view op);

private:
  sqlite3* db_ = nullptr;
};

// One prepared statement. bind() indexes from 1; step() returns true while there is a row.
class Statement {
public:
  Statement(sqlite3* db, std::string_view sql, std::string_view op);
  ~Statement();
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  // Clears the previous use and renames the operation for errors.
  Statement& reset(std::string_view op);
  Statement& bind(int i, std::int64_t v);
  Statement& bind(int i, int v) { return bind(i, static_cast<std::int64_t>(v)); }
  Statement& bind(int i, double v);
  Statement& bind(int i, std::string_view v);
  Statement& bind(int i, const char* v) { return bind(i, std::string_view(v)); }
  Statement& bind(int i, const std::string& v) { return bind(i, std::string_view(v)); }
  Statement& bind(int i, const nlohmann::json& v);  // null → SQL NULL, else its text
  Statement& bind_null(int i);
  template <class T> Statement& bind(int i, const std::optional<T>& v) {
    return v ? bind(i, *v) : bind_null(i);
  }

  bool step();
  // Ends this use (sqlite3_reset) so an unfinished SELECT does not pin a read snapshot.
  void release() { sqlite3_reset(stmt_); }
  void run() { while (step()) {} }  // for writes

  bool is_null(int col) const;
  std::int64_t i64(int col) const;
  int i32(int col) const { return static_cast<int>(i64(col)); }
  double f64(int col) const;
  std::string text(int col) const;
  std::optional<std::string> opt_text(int col) const;
  std::optional<std::int64_t> opt_i64(int col) const;
  std::optional<double> opt_f64(int col) const;
  nlohmann::json json(int col) const;  // SQL NULL → json null

private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
  std::string op_;
};

}  // namespace reach::db::detail
