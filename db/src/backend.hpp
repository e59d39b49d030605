#pragma once
// The two database engines behind one interface (private to reach_db): a connection that
// prepares statements, runs scripts and transactions, and a statement that binds by number
// and reads its rows by column. SQL is written once with SQLite's "?N" parameters; the
// PostgreSQL backend renumbers them to "$N" when it prepares a statement.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "reach/db/store.hpp"

namespace reach::db::detail {

enum class Dialect { sqlite, postgresql };
const char* dialect_name(Dialect d);  // "sqlite" | "postgresql": also the migrations' folder

class Statement {
public:
  virtual ~Statement() = default;

  // Clears the previous use and renames the operation for errors.
  virtual Statement& reset(std::string_view op) = 0;
  virtual Statement& bind(int i, std::int64_t v) = 0;
  virtual Statement& bind(int i, double v) = 0;  // NaN is bound as NULL
  virtual Statement& bind(int i, std::string_view v) = 0;
  virtual Statement& bind_null(int i) = 0;
  Statement& bind(int i, int v) { return bind(i, static_cast<std::int64_t>(v)); }
  Statement& bind(int i, bool v) { return bind(i, static_cast<std::int64_t>(v ? 1 : 0)); }
  Statement& bind(int i, const char* v) { return bind(i, std::string_view(v)); }
  Statement& bind(int i, const std::string& v) { return bind(i, std::string_view(v)); }
  Statement& bind(int i, const nlohmann::json& v) {  // null → SQL NULL, else its text
    return v.is_null() ? bind_null(i) : bind(i, std::string_view(v.dump()));
  }
  template <class T> Statement& bind(int i, const std::optional<T>& v) { return v ? bind(i, *v) : bind_null(i); }

  // Runs the statement on the first call; true while there is a row.
  virtual bool step() = 0;
  // Ends this use, so an unfinished SELECT does not pin a read snapshot.
  virtual void release() = 0;
  void run() { while (step()) {} }  // for writes

  virtual bool is_null(int col) const = 0;
  virtual std::int64_t i64(int col) const = 0;
  virtual double f64(int col) const = 0;  // NULL → NaN
  virtual std::string text(int col) const = 0;
  int i32(int col) const { return static_cast<int>(i64(col)); }
  std::optional<std::string> opt_text(int col) const {
    return is_null(col) ? std::nullopt : std::optional<std::string>(text(col));
  }
  std::optional<std::int64_t> opt_i64(int col) const {
    return is_null(col) ? std::nullopt : std::optional<std::int64_t>(i64(col));
  }
  std::optional<double> opt_f64(int col) const {
    return is_null(col) ? std::nullopt : std::optional<double>(f64(col));
  }
  nlohmann::json json(int col) const;  // SQL NULL → json null; text that is not JSON → db.sql

protected:
  std::string op_;
};

class Connection {
public:
  virtual ~Connection() = default;
  virtual Dialect dialect() const = 0;

  virtual std::unique_ptr<Statement> prepare(const std::string& sql, std::string_view op) = 0;
  // Runs every statement of `sql` (a migration); op names it in errors.
  virtual void exec(std::string_view sql, std::string_view op) = 0;

  // A write transaction: SQLite takes the write lock up front (BEGIN IMMEDIATE), so a busy
  // file fails at the start rather than half way.
  virtual void begin(std::string_view op) = 0;
  virtual void commit(std::string_view op) = 0;
  virtual void rollback() noexcept = 0;
  virtual bool in_transaction() const = 0;
  virtual std::int64_t changes() const = 0;  // rows the last INSERT/UPDATE/DELETE touched

  // Held while the migrations run, so that two processes opening one database at once apply
  // each migration once.
  virtual void lock_migrations() = 0;
  virtual void unlock_migrations() noexcept = 0;

  virtual void set_read_only(bool on) = 0;
  virtual std::string integrity_check() = 0;  // "ok" or the engine's report
};

// Throws db.open_failed (naming the target, never its password).
std::unique_ptr<Connection> open_sqlite(const std::string& path, const StoreOptions& o, bool read_only);
std::unique_ptr<Connection> open_postgresql(const std::string& url, const StoreOptions& o, bool read_only);
inline std::unique_ptr<Connection> open_connection(const std::string& target, const StoreOptions& o, bool read_only) {
  return is_postgresql_target(target) ? open_postgresql(target, o, read_only) : open_sqlite(target, o, read_only);
}

}  // namespace reach::db::detail
