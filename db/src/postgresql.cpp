#include "postgresql.hpp"

#include <libpq-fe.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <vector>

#include "backend.hpp"

namespace reach::db::detail {

std::string reason_for_sqlstate(std::string_view s) {
  if (s.starts_with("23")) return "constraint";
  if (s == "40001" || s == "40P01" || s == "55P03") return "busy";
  if (s.starts_with("08") || s.starts_with("53") || s == "57P01" || s == "57P02" || s == "57P03" || s == "25006")
    return "unwritable";
  return "sql";
}

std::string renumber_parameters(std::string_view sql, std::vector<int>& slot_of) {
  std::string out;
  out.reserve(sql.size() + 8);
  slot_of.assign(1, 0);
  int used = 0;
  char quote = 0;
  for (std::size_t i = 0; i < sql.size(); ++i) {
    const char c = sql[i];
    if (quote) {
      if (c == quote) quote = 0;
    } else if (c == '\'' || c == '"') {
      quote = c;
    } else if (c == '?' && i + 1 < sql.size() && std::isdigit(static_cast<unsigned char>(sql[i + 1]))) {
      std::size_t j = i + 1;
      while (j < sql.size() && std::isdigit(static_cast<unsigned char>(sql[j]))) ++j;
      const auto n = static_cast<std::size_t>(std::atoi(std::string(sql.substr(i + 1, j - i - 1)).c_str()));
      if (slot_of.size() <= n) slot_of.resize(n + 1, 0);
      if (slot_of[n] == 0) slot_of[n] = ++used;
      out += '$' + std::to_string(slot_of[n]);
      i = j - 1;
      continue;
    }
    out += c;
  }
  return out;
}

namespace {

constexpr std::int64_t kMigrationLock = 0x7265616368;  // "reach": pg_advisory_lock's key
constexpr const char* kMigrationLockWait = "60s";      // another server's migrations may take a while

std::string field(const PGresult* r, int code) {
  const char* v = r ? PQresultErrorField(r, code) : nullptr;
  return v ? v : "";
}

// The constraint messages in SQLite's words, so that a message names the same thing on both
// engines ("UNIQUE constraint failed: subjects.code").
std::string constraint_message(const PGresult* r, const std::string& state) {
  const std::string table = field(r, PG_DIAG_TABLE_NAME);
  if (state == "23505") {  // detail: Key (a, b)=(1, 2) already exists.
    const std::string detail = field(r, PG_DIAG_MESSAGE_DETAIL);
    const auto open = detail.find("Key ("), close = detail.find(")=");
    if (open == std::string::npos || close == std::string::npos) return "UNIQUE constraint failed: " + table;
    std::string cols = detail.substr(open + 5, close - open - 5), out;
    for (std::size_t p = 0; p <= cols.size();) {
      std::size_t e = cols.find(", ", p);
      if (e == std::string::npos) e = cols.size();
      out += (out.empty() ? "" : ", ") + table + "." + cols.substr(p, e - p);
      p = e + 2;
    }
    return "UNIQUE constraint failed: " + out;
  }
  if (state == "23503") return "FOREIGN KEY constraint failed";
  if (state == "23502") return "NOT NULL constraint failed: " + table + "." + field(r, PG_DIAG_COLUMN_NAME);
  if (state == "23514") return "CHECK constraint failed: " + field(r, PG_DIAG_CONSTRAINT_NAME);
  return field(r, PG_DIAG_MESSAGE_PRIMARY);
}

class PgConnection;

class PgStatement final : public Statement {
public:
  PgStatement(PgConnection& c, const std::string& sql, std::string_view op);
  ~PgStatement() override { release(); }

  Statement& reset(std::string_view op) override {
    release();
    for (auto& p : params_) p.reset();
    op_ = op;
    return *this;
  }
  Statement& bind(int i, std::int64_t v) override { return set(i, std::to_string(v)); }
  Statement& bind(int i, double v) override {
    if (std::isnan(v)) return bind_null(i);
    if (std::isinf(v)) return set(i, v > 0 ? "Infinity" : "-Infinity");
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return set(i, buf);
  }
  Statement& bind(int i, std::string_view v) override { return set(i, std::string(v)); }
  Statement& bind_null(int i) override {
    slot(i).reset();
    return *this;
  }
  bool step() override;
  void release() override {
    if (res_) PQclear(res_);
    res_ = nullptr;
    row_ = -1;
  }

  bool is_null(int col) const override { return PQgetisnull(res_, row_, col) != 0; }
  std::int64_t i64(int col) const override { return std::strtoll(PQgetvalue(res_, row_, col), nullptr, 10); }
  double f64(int col) const override { return is_null(col) ? std::nan("") : std::strtod(PQgetvalue(res_, row_, col), nullptr); }
  std::string text(int col) const override {
    return std::string(PQgetvalue(res_, row_, col), static_cast<std::size_t>(PQgetlength(res_, row_, col)));
  }

private:
  std::optional<std::string>& slot(int i) {
    if (i < 1 || i >= static_cast<int>(slot_of_.size()) || slot_of_[static_cast<std::size_t>(i)] == 0)
      throw DbError("sql", op_ + ": parameter " + std::to_string(i) + " is not in the statement");
    return params_[static_cast<std::size_t>(slot_of_[static_cast<std::size_t>(i)] - 1)];
  }
  Statement& set(int i, std::string v) {
    slot(i) = std::move(v);
    return *this;
  }
  void prepare();

  PgConnection& conn_;
  std::string sql_;  // with $N parameters
  std::string name_;
  std::uint64_t prepared_in_ = 0;  // the connection generation it was prepared on (0: not yet)
  std::vector<int> slot_of_;  // the store's parameter number → PostgreSQL's
  std::vector<std::optional<std::string>> params_;
  PGresult* res_ = nullptr;
  int row_ = -1;
};

class PgConnection final : public Connection {
public:
  PgConnection(const std::string& url, const StoreOptions& o, bool read_only)
      : where_(redacted_target(url)), read_only_(read_only), lock_timeout_ms_(o.busy_timeout_ms) {
    const std::string timeout = std::to_string(std::max(2, (o.busy_timeout_ms + 999) / 1000));
    // Keywords before dbname are defaults the URI's own parameters override.
    const char* keys[] = {"connect_timeout", "fallback_application_name", "dbname", nullptr};
    const char* values[] = {timeout.c_str(), "reach", url.c_str(), nullptr};
    conn_ = PQconnectdbParams(keys, values, 1);
    if (!conn_ || PQstatus(conn_) != CONNECTION_OK) {
      std::string msg = conn_ ? PQerrorMessage(conn_) : "out of memory";
      while (!msg.empty() && (msg.back() == '\n' || msg.back() == ' ')) msg.pop_back();
      PQfinish(conn_);
      conn_ = nullptr;
      throw DbError("open_failed", "open " + where_ + ": " + msg);
    }
    try {
      configure();
    } catch (const DbError& e) {
      throw DbError("open_failed", "open " + where_ + ": " + e.what());
    }
  }
  ~PgConnection() override { PQfinish(conn_); }

  PGconn* get() const { return conn_; }
  std::uint64_t generation() const { return generation_; }
  std::string next_name() { return "reach_" + std::to_string(++n_statements_); }

  // Before a use outside a transaction: a connection the server dropped (a restart) is
  // opened again; the statements prepare themselves again on it.
  void ensure_connected() {
    if (PQstatus(conn_) == CONNECTION_OK || in_transaction()) return;
    PQreset(conn_);
    if (PQstatus(conn_) != CONNECTION_OK) return;  // the next call fails with the reason
    ++generation_;
    configure();
  }

  // Throws the DbError of a failed result (which it clears), naming op.
  [[noreturn]] void fail(PGresult* r, std::string_view op) {
    std::string state = field(r, PG_DIAG_SQLSTATE);
    std::string msg;
    if (state.empty() && PQstatus(conn_) != CONNECTION_OK) {
      state = "08006";
      msg = "connection to " + where_ + " lost: " + std::string(PQerrorMessage(conn_));
      while (!msg.empty() && msg.back() == '\n') msg.pop_back();
    } else if (state.starts_with("23")) {
      msg = constraint_message(r, state);
    } else {
      msg = field(r, PG_DIAG_MESSAGE_PRIMARY);
      if (msg.empty()) msg = PQerrorMessage(conn_);
      if (!state.empty()) msg += " (SQLSTATE " + state + ")";
    }
    if (r) PQclear(r);
    throw DbError(reason_for_sqlstate(state), std::string(op) + ": " + msg);
  }
  // r if it succeeded, else fail(r).
  PGresult* check(PGresult* r, std::string_view op) {
    const auto st = r ? PQresultStatus(r) : PGRES_FATAL_ERROR;
    if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK) fail(r, op);
    const char* cmd = PQcmdStatus(r);
    if (cmd && (std::string_view(cmd).starts_with("INSERT") || std::string_view(cmd).starts_with("UPDATE") ||
                std::string_view(cmd).starts_with("DELETE")))
      changes_ = std::strtoll(PQcmdTuples(r), nullptr, 10);
    return r;
  }
  void run(const std::string& sql, std::string_view op) { PQclear(check(PQexec(conn_, sql.c_str()), op)); }

  Dialect dialect() const override { return Dialect::postgresql; }
  std::unique_ptr<Statement> prepare(const std::string& sql, std::string_view op) override {
    return std::make_unique<PgStatement>(*this, sql, op);
  }
  void exec(std::string_view sql, std::string_view op) override {
    ensure_connected();
    run(std::string(sql), op);
  }
  void begin(std::string_view op) override {
    ensure_connected();
    run("BEGIN", op);
  }
  void commit(std::string_view op) override {
    PGresult* r = check(PQexec(conn_, "COMMIT"), op);
    const bool committed = std::string_view(PQcmdStatus(r)) == "COMMIT";
    PQclear(r);
    if (!committed) throw DbError("sql", std::string(op) + ": the transaction was rolled back");
  }
  void rollback() noexcept override {
    const auto st = PQtransactionStatus(conn_);
    if (st == PQTRANS_INTRANS || st == PQTRANS_INERROR) PQclear(PQexec(conn_, "ROLLBACK"));
  }
  bool in_transaction() const override {
    const auto st = PQtransactionStatus(conn_);
    return st == PQTRANS_INTRANS || st == PQTRANS_INERROR || st == PQTRANS_ACTIVE;
  }
  std::int64_t changes() const override { return changes_; }

  void lock_migrations() override {
    ensure_connected();
    run(std::string("SET lock_timeout = '") + kMigrationLockWait + "'", "lock_migrations");
    run("SELECT pg_advisory_lock(" + std::to_string(kMigrationLock) + ")", "lock_migrations");
    set_lock_timeout();
  }
  void unlock_migrations() noexcept override {
    PQclear(PQexec(conn_, ("SELECT pg_advisory_unlock(" + std::to_string(kMigrationLock) + ")").c_str()));
  }
  void set_read_only(bool on) override {
    ensure_connected();
    run(on ? "SET default_transaction_read_only = on" : "SET default_transaction_read_only = off", "set_read_only");
    read_only_ = on;
  }
  std::string integrity_check() override {
    exec("SELECT 1", "integrity_check");
    return "ok";
  }

private:
  void set_lock_timeout() { run("SET lock_timeout = " + std::to_string(lock_timeout_ms_), "open_settings"); }
  void configure() {
    PQsetNoticeProcessor(conn_, [](void*, const char*) {}, nullptr);  // "already exists, skipping" and the like
    set_lock_timeout();
    run(read_only_ ? "SET default_transaction_read_only = on" : "SET default_transaction_read_only = off",
        "open_settings");
  }

  PGconn* conn_ = nullptr;
  std::string where_;
  bool read_only_;
  int lock_timeout_ms_;
  std::uint64_t generation_ = 1;
  std::uint64_t n_statements_ = 0;
  std::int64_t changes_ = 0;
};

PgStatement::PgStatement(PgConnection& c, const std::string& sql, std::string_view op) : conn_(c) {
  op_ = op;
  sql_ = renumber_parameters(sql, slot_of_);
  params_.resize(static_cast<std::size_t>(*std::max_element(slot_of_.begin(), slot_of_.end())));
  prepare();
}

void PgStatement::prepare() {
  name_ = conn_.next_name();
  PQclear(conn_.check(PQprepare(conn_.get(), name_.c_str(), sql_.c_str(), 0, nullptr), op_));
  prepared_in_ = conn_.generation();
}

bool PgStatement::step() {
  if (!res_) {
    conn_.ensure_connected();
    if (prepared_in_ != conn_.generation()) prepare();
    std::vector<const char*> values(params_.size());
    for (std::size_t i = 0; i < params_.size(); ++i) values[i] = params_[i] ? params_[i]->c_str() : nullptr;
    res_ = conn_.check(PQexecPrepared(conn_.get(), name_.c_str(), static_cast<int>(values.size()), values.data(),
                                      nullptr, nullptr, 0),
                       op_);
  }
  return ++row_ < PQntuples(res_);
}

}  // namespace

std::unique_ptr<Connection> open_postgresql(const std::string& url, const StoreOptions& o, bool read_only) {
  return std::make_unique<PgConnection>(url, o, read_only);
}

}  // namespace reach::db::detail
