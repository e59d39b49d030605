#include "sqlite.hpp"

#include <filesystem>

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

void fail(sqlite3* db, int rc, std::string_view op) {
  std::string msg = db ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  throw DbError(reason_for(rc), std::string(op) + ": " + msg);
}

Connection::Connection(const std::string& path) {
  const int rc = sqlite3_open_v2(path.c_str(), &db_,
                                 SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX,
                                 nullptr);
  if (rc != SQLITE_OK) {
    std::string msg = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
    sqlite3_close_v2(db_);
    db_ = nullptr;
    throw DbError("open_failed", "open " + path + ": " + msg);
  }
  sqlite3_extended_result_codes(db_, 1);
}

Connection::~Connection() {
  if (db_) sqlite3_close_v2(db_);  // statements are finalized by their owners first
}

void Connection::exec(std::string_view sql, std::string_view op) {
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
    if (rc != SQLITE_DONE) {
      sqlite3_finalize(st);
      fail(db_, rc, op);
    }
    sqlite3_finalize(st);
  }
}

Statement::Statement(sqlite3* db, std::string_view sql, std::string_view op) : db_(db), op_(op) {
  const int rc = sqlite3_prepare_v3(db, sql.data(), static_cast<int>(sql.size()),
                                    SQLITE_PREPARE_PERSISTENT, &stmt_, nullptr);
  if (rc != SQLITE_OK) fail(db, rc, op);
}

Statement::~Statement() { sqlite3_finalize(stmt_); }

Statement& Statement::reset(std::string_view op) {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
  op_ = op;
  return *this;
}

#define REACH_CHECK_BIND(expr)                          \
  do {                                                  \
    const int rc_ = (expr);                             \
    if (rc_ != SQLITE_OK) fail(db_, rc_, op_);          \
  } while (0)

Statement& Statement::bind(int i, std::int64_t v) {
  REACH_CHECK_BIND(sqlite3_bind_int64(stmt_, i, v));
  return *this;
}
Statement& Statement::bind(int i, double v) {
  REACH_CHECK_BIND(sqlite3_bind_double(stmt_, i, v));
  return *this;
}
Statement& Statement::bind(int i, std::string_view v) {
  REACH_CHECK_BIND(sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
  return *this;
}
Statement& Statement::bind(int i, const nlohmann::json& v) {
  if (v.is_null()) return bind_null(i);
  return bind(i, std::string_view(v.dump()));
}
Statement& Statement::bind_null(int i) {
  REACH_CHECK_BIND(sqlite3_bind_null(stmt_, i));
  return *this;
}
#undef REACH_CHECK_BIND

bool Statement::step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  sqlite3_reset(stmt_);  // leaves the statement reusable, and releases its locks
  fail(db_, rc, op_);
}

bool Statement::is_null(int col) const { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }
std::int64_t Statement::i64(int col) const { return sqlite3_column_int64(stmt_, col); }
double Statement::f64(int col) const { return sqlite3_column_double(stmt_, col); }
std::string Statement::text(int col) const {
  const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, col));
  return p ? std::string(p, static_cast<std::size_t>(sqlite3_column_bytes(stmt_, col))) : std::string();
}
std::optional<std::string> Statement::opt_text(int col) const {
  if (is_null(col)) return std::nullopt;
  return text(col);
}
std::optional<std::int64_t> Statement::opt_i64(int col) const {
  if (is_null(col)) return std::nullopt;
  return i64(col);
}
std::optional<double> Statement::opt_f64(int col) const {
  if (is_null(col)) return std::nullopt;
  return f64(col);
}
nlohmann::json Statement::json(int col) const {
  if (is_null(col)) return nullptr;
  try {
    return nlohmann::json::parse(text(col));
  } catch (const nlohmann::json::exception& e) {
    throw DbError("sql", op_ + ": column " + std::to_string(col) + " is not JSON: " + e.what());
  }
}

}  // namespace reach::db::detail
