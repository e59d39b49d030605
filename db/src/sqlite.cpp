#include "sqlite.hpp"

#include <sqlite3.h>

#include <cmath>
#include <filesystem>

#include "backend.hpp"

namespace reach::db::detail {

std::string reason_for(int rc) {
  switch (rc & 0xff) {  // the primary code; extended codes keep it in the low byte
    case SQLITE_CONSTRAINT: return "constraint";
    case SQLITE_FULL:
    case SQLITE_READONLY:
    case SQLITE_IOERR:
    case SQLITE_CANTOPEN: return "unwritable";
    case SQLITE_BUSY:
    case SQLITE_LOCKED: return "busy";
    default: return "sql";
  }
}

namespace {

[[noreturn]] void fail(sqlite3* db, int rc, std::string_view op) {
  std::string msg = db ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  throw DbError(reason_for(rc), std::string(op) + ": " + msg);
}

class SqliteStatement final : public Statement {
public:
  SqliteStatement(sqlite3* db, const std::string& sql, std::string_view op) : db_(db) {
    op_ = op;
    const int rc = sqlite3_prepare_v3(db, sql.data(), static_cast<int>(sql.size()), SQLITE_PREPARE_PERSISTENT,
                                      &stmt_, nullptr);
    if (rc != SQLITE_OK) fail(db, rc, op);
  }
  ~SqliteStatement() override { sqlite3_finalize(stmt_); }

  Statement& reset(std::string_view op) override {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
    op_ = op;
    return *this;
  }
  Statement& bind(int i, std::int64_t v) override { return check(sqlite3_bind_int64(stmt_, i, v)); }
  Statement& bind(int i, double v) override {
    return std::isnan(v) ? bind_null(i) : check(sqlite3_bind_double(stmt_, i, v));
  }
  Statement& bind(int i, std::string_view v) override {
    return check(sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
  }
  Statement& bind_null(int i) override { return check(sqlite3_bind_null(stmt_, i)); }

  bool step() override {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    sqlite3_reset(stmt_);  // leaves the statement reusable, and releases its locks
    fail(db_, rc, op_);
  }
  void release() override { sqlite3_reset(stmt_); }

  bool is_null(int col) const override { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }
  std::int64_t i64(int col) const override { return sqlite3_column_int64(stmt_, col); }
  double f64(int col) const override { return is_null(col) ? std::nan("") : sqlite3_column_double(stmt_, col); }
  std::string text(int col) const override {
    const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, col));
    return p ? std::string(p, static_cast<std::size_t>(sqlite3_column_bytes(stmt_, col))) : std::string();
  }

private:
  Statement& check(int rc) {
    if (rc != SQLITE_OK) fail(db_, rc, op_);
    return *this;
  }
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

class SqliteConnection final : public Connection {
public:
  SqliteConnection(const std::string& path, int flags) {
    const int rc = sqlite3_open_v2(path.c_str(), &db_, flags | SQLITE_OPEN_NOMUTEX, nullptr);
    if (rc != SQLITE_OK) {
      std::string msg = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
      sqlite3_close_v2(db_);
      db_ = nullptr;
      throw DbError("open_failed", "open " + path + ": " + msg);
    }
    sqlite3_extended_result_codes(db_, 1);
  }
  ~SqliteConnection() override { sqlite3_close_v2(db_); }  // its statements are finalized first

  Dialect dialect() const override { return Dialect::sqlite; }
  std::unique_ptr<Statement> prepare(const std::string& sql, std::string_view op) override {
    return std::make_unique<SqliteStatement>(db_, sql, op);
  }
  void exec(std::string_view sql, std::string_view op) override {
    // One statement at a time through prepare_v2 (no sqlite3_exec string building).
    const char* p = sql.data();
    const char* end = sql.data() + sql.size();
    while (p < end) {
      sqlite3_stmt* st = nullptr;
      const char* tail = nullptr;
      int rc = sqlite3_prepare_v2(db_, p, static_cast<int>(end - p), &st, &tail);
      if (rc != SQLITE_OK) fail(db_, rc, op);
      p = tail ? tail : end;
      if (!st) continue;  // whitespace or a comment
      while ((rc = sqlite3_step(st)) == SQLITE_ROW) {}
      sqlite3_finalize(st);
      if (rc != SQLITE_DONE) fail(db_, rc, op);
    }
  }
  void begin(std::string_view op) override { exec("BEGIN IMMEDIATE", op); }
  void commit(std::string_view op) override { exec("COMMIT", op); }
  void rollback() noexcept override {
    if (in_transaction()) sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);  // else SQLite did
  }
  bool in_transaction() const override { return !sqlite3_get_autocommit(db_); }
  std::int64_t changes() const override { return sqlite3_changes64(db_); }
  // BEGIN IMMEDIATE around each migration is the lock: the version is read again under it.
  void lock_migrations() override {}
  void unlock_migrations() noexcept override {}
  void set_read_only(bool on) override { exec(on ? "PRAGMA query_only = 1" : "PRAGMA query_only = 0", "set_read_only"); }
  std::string integrity_check() override {
    auto s = prepare("PRAGMA integrity_check", "integrity_check");
    std::string out;
    while (s->step()) {
      if (!out.empty()) out += '\n';
      out += s->text(0);
    }
    return out;
  }

  void configure(const StoreOptions& o, bool read_only, const std::string& path) {
    try {
      sqlite3_busy_timeout(db_, o.busy_timeout_ms);
      if (read_only) {
        exec("PRAGMA query_only = 1; PRAGMA foreign_keys = ON;", "open_pragmas");
      } else {
        // WAL: readers never block the writer; NORMAL sync is durable across application
        // crashes in WAL mode (a power cut may lose the last transactions, never corrupt).
        exec("PRAGMA journal_mode = WAL; PRAGMA synchronous = NORMAL; PRAGMA foreign_keys = ON;", "open_pragmas");
      }
    } catch (const DbError& e) {
      throw DbError("open_failed", "open " + path + ": " + e.what());
    }
  }

private:
  sqlite3* db_ = nullptr;
};

}  // namespace

std::unique_ptr<Connection> open_sqlite(const std::string& path, const StoreOptions& o, bool read_only) {
  const std::filesystem::path file(path);
  std::error_code ec;
  if (read_only) {
    if (!std::filesystem::is_regular_file(file, ec))
      throw DbError("open_failed", "open " + path + ": no such database file");
  } else if (file.has_parent_path()) {
    std::filesystem::create_directories(file.parent_path(), ec);
    if (ec) throw DbError("open_failed", "create directory " + file.parent_path().string() + ": " + ec.message());
  }
  auto c = std::make_unique<SqliteConnection>(path, SQLITE_OPEN_READWRITE | (read_only ? 0 : SQLITE_OPEN_CREATE));
  c->configure(o, read_only, path);
  return c;
}

}  // namespace reach::db::detail
