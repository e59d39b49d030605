#include "pg_test_db.hpp"

#include "pg_test_server.hpp"

#include <libpq-fe.h>
#include <sqlite3.h>
#include <unistd.h>

#include <atomic>
#include <functional>
#include <type_traits>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <sstream>
#include <stdexcept>

namespace reach::testing {

namespace fs = std::filesystem;

std::string backend_name(Backend b) { return b == Backend::postgresql ? "postgresql" : "sqlite"; }

namespace {

const char* const kStoreTables =
    "subjects, tokens, recordings, calibrations, models, sessions, trials, steps, frame_reports, events, experiments";

// The URL with its database replaced: postgresql://postgres@/DB?host=...
std::string with_database(const std::string& url, const std::string& db) {
  const auto slash = url.find('/', url.find("://") + 3);
  const auto q = url.find('?', slash);
  return url.substr(0, slash + 1) + db + (q == std::string::npos ? "" : url.substr(q));
}

std::string database_of(const std::string& url) {
  const auto slash = url.find('/', url.find("://") + 3);
  return url.substr(slash + 1, url.find('?', slash) - slash - 1);
}

struct PgConn {
  PGconn* c;
  explicit PgConn(const std::string& url) : c(PQconnectdb(url.c_str())) {
    if (PQstatus(c) != CONNECTION_OK) {
      const std::string msg = PQerrorMessage(c);
      PQfinish(c);
      throw std::runtime_error("connect " + url + ": " + msg);
    }
    PQsetNoticeProcessor(c, [](void*, const char*) {}, nullptr);
  }
  ~PgConn() { PQfinish(c); }
  // The SQLSTATE of sql ("" when it succeeds); the first value of its first row in *value.
  std::string run(const std::string& sql, std::string* value = nullptr, std::string* message = nullptr) {
    PGresult* r = PQexec(c, sql.c_str());
    const auto st = PQresultStatus(r);
    std::string state;
    if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK) {
      const char* s = PQresultErrorField(r, PG_DIAG_SQLSTATE);
      state = s ? s : "08006";
      if (message) *message = PQresultErrorMessage(r);
    } else if (value && PQntuples(r) > 0) {
      *value = PQgetvalue(r, 0, 0);
    }
    PQclear(r);
    return state;
  }
};

std::string pg_reason(const std::string& state) {
  if (state.empty()) return "";
  if (state.rfind("23", 0) == 0) return "constraint";
  if (state == "40001" || state == "40P01" || state == "55P03") return "busy";
  if (state.rfind("08", 0) == 0 || state.rfind("53", 0) == 0 || state == "25006") return "unwritable";
  return "sql";
}

std::string sqlite_reason(int rc) {
  switch (rc & 0xff) {
    case SQLITE_OK: return "";
    case SQLITE_CONSTRAINT: return "constraint";
    case SQLITE_BUSY: case SQLITE_LOCKED: return "busy";
    case SQLITE_FULL: case SQLITE_READONLY: case SQLITE_IOERR: case SQLITE_CANTOPEN: return "unwritable";
    default: return "sql";
  }
}

struct SqliteConn {
  sqlite3* db = nullptr;
  explicit SqliteConn(const std::string& file) {
    if (sqlite3_open(file.c_str(), &db) != SQLITE_OK) throw std::runtime_error("open " + file + ": " + sqlite3_errmsg(db));
  }
  ~SqliteConn() { sqlite3_close(db); }
  int exec(const std::string& sql, std::string* message = nullptr) {
    char* err = nullptr;
    const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err);
    if (message) *message = err ? err : "";
    sqlite3_free(err);
    return rc;
  }
};

// Holds a connection (and its lock) until release().
class HeldLock final : public TestDb::WriteLock {
public:
  template <class Conn> explicit HeldLock(std::shared_ptr<Conn> c) : release_([c]() mutable {
    if constexpr (std::is_same_v<Conn, SqliteConn>) c->exec("ROLLBACK");
    else c->run("ROLLBACK");
    c.reset();
  }) {}
  void release() override {
    if (release_) release_();
    release_ = nullptr;
  }
  ~HeldLock() override { release(); }

private:
  std::function<void()> release_;
};

std::string fresh_database_name() {
  static std::atomic<int> n{0};
  return "reach_t" + std::to_string(getpid()) + "_" + std::to_string(++n);
}

}  // namespace

const std::string& pg_server_url() {
  static std::once_flag once;
  static std::string url, error;
  static std::unique_ptr<PgTestServer> own;
  std::call_once(once, [] {
    if (const char* st = std::getenv("REACH_TEST_PG_STATE"); st && *st) {
      const fs::path state(st);
      std::error_code ec;
      if (!fs::exists(state, ec)) {
        error = "the state file " + state.string() + " of the ctest fixture db.postgresql_server_start is missing "
                "(did that test run? `ctest -R db.postgresql_server` starts and stops the server)";
        return;
      }
      url = pg_state_value(state, "url");
      if (url.empty()) error = pg_state_value(state, "error");
      if (url.empty() && error.empty()) error = state.string() + " names no server";
      return;
    }
    own = std::make_unique<PgTestServer>();
    url = own->url();
    error = own->error();
  });
  if (url.empty()) throw std::runtime_error("no PostgreSQL server for the tests: " + error);
  return url;
}

TestDb::TestDb(Backend b) : backend_(b) {
  if (b == Backend::sqlite) {
    target_ = (dir_ / "var" / "reach.db").string();
  } else {
    target_ = another("main");
  }
}

TestDb::~TestDb() {
  if (databases_.empty()) return;
  try {
    PgConn admin(pg_server_url());
    for (const auto& db : databases_) admin.run("DROP DATABASE IF EXISTS " + db + " WITH (FORCE)");
  } catch (...) {  // the server is gone: the watchdog removes it with its databases
  }
}

std::string TestDb::another(const std::string& name) {
  if (backend_ == Backend::sqlite) return (dir_ / (name + ".db")).string();
  const std::string db = fresh_database_name() + "_" + name;
  PgConn admin(pg_server_url());
  std::string msg;
  if (!admin.run("CREATE DATABASE " + db, nullptr, &msg).empty())
    throw std::runtime_error("CREATE DATABASE " + db + ": " + msg);
  databases_.push_back(db);
  return with_database(pg_server_url(), db);
}

std::string TestDb::missing() const {
  if (backend_ == Backend::sqlite) return (dir_ / "missing.db").string();
  return with_database(pg_server_url(), database_of(target_) + "_missing");
}

bool TestDb::exists(const std::string& target) const {
  if (backend_ == Backend::sqlite) return fs::exists(target);
  PgConn admin(pg_server_url());
  std::string n;
  admin.run("SELECT COUNT(*) FROM pg_database WHERE datname = '" + database_of(target) + "'", &n);
  return n == "1";
}

fs::path TestDb::migrations_dir() const {
  return fs::path(REACH_SOURCE_DIR) / "db" / "migrations" / backend_name(backend_);
}

void TestDb::exec_on(const std::string& target, const std::string& sql) const {
  std::string msg;
  if (backend_ == Backend::sqlite) {
    SqliteConn c(target);
    ASSERT_EQ(c.exec(sql, &msg), SQLITE_OK) << sql << ": " << msg;
  } else {
    PgConn c(target);
    ASSERT_EQ(c.run(sql, nullptr, &msg), "") << sql << ": " << msg;
  }
}

std::int64_t TestDb::count_on(const std::string& target, const std::string& sql) const {
  std::string value, msg;
  if (backend_ == Backend::sqlite) {
    SqliteConn c(target);
    sqlite3_stmt* st = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(c.db, sql.c_str(), -1, &st, nullptr), SQLITE_OK) << sqlite3_errmsg(c.db);
    std::int64_t n = -1;
    if (st && sqlite3_step(st) == SQLITE_ROW) n = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
    return n;
  }
  PgConn c(target);
  EXPECT_EQ(c.run(sql, &value, &msg), "") << sql << ": " << msg;
  return value.empty() ? -1 : std::stoll(value);
}

std::string TestDb::error_reason(const std::string& sql) const {
  if (backend_ == Backend::sqlite) return sqlite_reason(SqliteConn(target_).exec(sql));
  return pg_reason(PgConn(target_).run(sql));
}

bool TestDb::table_exists_on(const std::string& target, const std::string& table) const {
  if (backend_ == Backend::sqlite)
    return count_on(target, "SELECT COUNT(*) FROM sqlite_master WHERE type = 'table' AND name = '" + table + "'") == 1;
  return count_on(target, "SELECT COUNT(*) FROM information_schema.tables WHERE table_schema = current_schema()"
                          " AND table_name = '" + table + "'") == 1;
}

std::unique_ptr<TestDb::WriteLock> TestDb::write_lock() const {
  std::string msg;
  if (backend_ == Backend::sqlite) {
    auto c = std::make_shared<SqliteConn>(target_);
    EXPECT_EQ(c->exec("BEGIN IMMEDIATE", &msg), SQLITE_OK) << msg;
    return std::make_unique<HeldLock>(c);
  }
  auto c = std::make_shared<PgConn>(target_);
  EXPECT_EQ(c->run(std::string("BEGIN; LOCK TABLE ") + kStoreTables + " IN EXCLUSIVE MODE", nullptr, &msg), "") << msg;
  return std::make_unique<HeldLock>(c);
}

}  // namespace reach::testing
