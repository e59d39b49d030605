#pragma once
// The store's tests run on both engines: TestDb is one fresh, empty database of either, with
// what a test needs besides the store itself (SQL on a connection of its own, a table check,
// another process's write lock). The PostgreSQL databases live on a real server the tests
// start (tests/support/pg_test_server.sh), and a test that cannot have one fails saying why.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <ostream>
#include <string>

#include <gtest/gtest.h>

#include "test_util.hpp"

namespace reach::testing {

enum class Backend { sqlite, postgresql };
inline const Backend kBackends[] = {Backend::sqlite, Backend::postgresql};
std::string backend_name(Backend b);  // "sqlite" | "postgresql"
inline void PrintTo(Backend b, std::ostream* os) { *os << backend_name(b); }  // "# GetParam() = sqlite"
// For INSTANTIATE_TEST_SUITE_P: tests named Suite.Case/sqlite and Suite.Case/postgresql.
struct BackendName {
  std::string operator()(const ::testing::TestParamInfo<Backend>& i) const { return backend_name(i.param); }
};

// The URL of the tests' PostgreSQL server's maintenance database ("postgresql://postgres@/
// postgres?host=/tmp/reach-pg-..."): the one the ctest fixture started (REACH_TEST_PG_STATE
// names its state file), else one this process starts for itself and stops at exit. Throws
// std::runtime_error saying exactly why when there is none.
const std::string& pg_server_url();

class TestDb {
public:
  explicit TestDb(Backend b);
  ~TestDb();
  TestDb(const TestDb&) = delete;
  TestDb& operator=(const TestDb&) = delete;

  Backend backend() const { return backend_; }
  // What Store::open takes: a file path not created yet (its directory neither), or the URL
  // of a new empty database.
  const std::string& target() const { return target_; }
  // Another fresh empty database beside it (removed with it), named after `name`.
  std::string another(const std::string& name);
  // A database that does not exist (and that open_read_only must not create).
  std::string missing() const;
  bool exists(const std::string& target) const;
  // db/migrations/<sqlite|postgresql> of the source tree.
  std::filesystem::path migrations_dir() const;

  // SQL on a connection of its own (not the store's), on target() unless another is given.
  void exec(const std::string& sql) const { exec_on(target_, sql); }
  void exec_on(const std::string& target, const std::string& sql) const;
  // The first column of the first row as an integer (-1 when there is no row).
  std::int64_t count(const std::string& sql) const { return count_on(target_, sql); }
  std::int64_t count_on(const std::string& target, const std::string& sql) const;
  // The store's DbError reason for SQL run on a connection of its own: "" when it succeeds,
  // else "constraint", "busy", "unwritable" or "sql".
  std::string error_reason(const std::string& sql) const;
  bool table_exists(const std::string& table) const { return table_exists_on(target_, table); }
  bool table_exists_on(const std::string& target, const std::string& table) const;

  // Another process's connection holding the write lock on every table of the store until
  // release() (SQLite: BEGIN IMMEDIATE; PostgreSQL: LOCK TABLE ... IN EXCLUSIVE MODE, which
  // lets reads go on as SQLite's WAL does). Works as root too, where chmod would not.
  class WriteLock {
  public:
    virtual ~WriteLock() = default;
    virtual void release() = 0;
  };
  std::unique_ptr<WriteLock> write_lock() const;

private:
  Backend backend_;
  TempDir dir_{"reach_db_test"};
  std::string target_;
  std::vector<std::string> databases_;  // PostgreSQL: every database made, dropped at the end
};

}  // namespace reach::testing
