#pragma once
// What every part of the store shares (private to reach_db): the connection behind its mutex,
// the statement cache, write transactions, and rows read and bound through one table of
// (column, member) pairs per row type, so a column list is written once.
#include <chrono>
#include <cmath>
#include <cstdint>
#include <deque>
#include <initializer_list>
#include <mutex>
#include <string>
#include <string_view>
#include <type_traits>
#include <unordered_map>
#include <utility>
#include <variant>
#include <vector>

#include "backend.hpp"
#include "reach/db/store.hpp"

namespace reach::db::detail {

// One stored column of the row type T: its name and the member it is read into and bound from.
// A double's NaN is stored as NULL and read back as NaN; a vector<double> is one JSON array
// (JSON has no NaN: null).
template <class T>
struct Column {
  using Member = std::variant<std::int64_t T::*, int T::*, bool T::*, double T::*, std::string T::*,
                              nlohmann::json T::*, std::optional<std::int64_t> T::*, std::optional<double> T::*,
                              std::optional<std::string> T::*, std::vector<double> T::*>;
  const char* name;
  Member member;
};
template <class T> using Columns = std::vector<Column<T>>;

// "a, b, c" of cols[from..].
template <class T> std::string column_list(const Columns<T>& cols, std::size_t from = 0) {
  std::string out;
  for (std::size_t i = from; i < cols.size(); ++i) {
    if (!out.empty()) out += ", ";
    out += cols[i].name;
  }
  return out;
}

// Column i of the result is cols[i].
template <class T> T read_row(const Statement& s, const Columns<T>& cols) {
  T row{};
  for (int i = 0; i < static_cast<int>(cols.size()); ++i)
    std::visit([&](auto m) {
      auto& v = row.*m;
      using V = std::decay_t<decltype(v)>;
      if constexpr (std::is_same_v<V, std::int64_t>) v = s.i64(i);
      else if constexpr (std::is_same_v<V, int>) v = s.i32(i);
      else if constexpr (std::is_same_v<V, bool>) v = s.i64(i) != 0;
      else if constexpr (std::is_same_v<V, double>) v = s.f64(i);
      else if constexpr (std::is_same_v<V, std::string>) v = s.text(i);
      else if constexpr (std::is_same_v<V, nlohmann::json>) v = s.json(i);
      else if constexpr (std::is_same_v<V, std::optional<std::int64_t>>) v = s.opt_i64(i);
      else if constexpr (std::is_same_v<V, std::optional<double>>) v = s.opt_f64(i);
      else if constexpr (std::is_same_v<V, std::optional<std::string>>) v = s.opt_text(i);
      else
        for (const auto& x : s.json(i)) v.push_back(x.is_number() ? x.get<double>() : std::nan(""));
    }, cols[i].member);
  return row;
}

// Binds cols[from..] of row as parameters ?first, ?first + 1, ...
template <class T>
void bind_row(Statement& s, const Columns<T>& cols, const T& row, std::size_t from, int first = 1) {
  for (std::size_t i = from; i < cols.size(); ++i)
    std::visit([&](auto m) {
      const auto& v = row.*m;
      const int p = first + static_cast<int>(i - from);
      if constexpr (std::is_same_v<std::decay_t<decltype(v)>, std::vector<double>>) s.bind(p, nlohmann::json(v));
      else s.bind(p, v);
    }, cols[i].member);
}

// "INSERT INTO table (cols[from..]) VALUES (?1, ...)[, (...) for each further row]", with
// "RETURNING <every column>" if asked.
template <class T>
std::string insert_sql(std::string_view table, const Columns<T>& cols, std::size_t from, bool returning,
                       std::size_t rows = 1) {
  const std::size_t n = cols.size() - from;
  std::string values;
  for (std::size_t r = 0; r < rows; ++r) {
    values += r ? ", (" : "(";
    for (std::size_t i = 0; i < n; ++i) values += (i ? ", ?" : "?") + std::to_string(r * n + i + 1);
    values += ")";
  }
  std::string sql = "INSERT INTO " + std::string(table) + " (" + column_list(cols, from) + ") VALUES " + values;
  if (returning) sql += " RETURNING " + column_list(cols);
  return sql;
}

// "SELECT <every column> FROM table <rest>".
template <class T> std::string select_sql(const Columns<T>& cols, std::string_view table, std::string_view rest) {
  return "SELECT " + column_list(cols) + " FROM " + std::string(table) + " " + std::string(rest);
}

// ISO-8601 UTC with milliseconds, as utc_now() writes it: such strings sort as their times.
std::string utc_text(std::chrono::system_clock::time_point when);

// Bad enum values are the caller's: reach::InvalidArgument naming the parameter.
void require_one_of(std::string_view param, const std::string& v, std::initializer_list<const char*> allowed);
void check_page(const PageRequest& p);
inline nlohmann::json or_object(const nlohmann::json& j) { return j.is_null() ? nlohmann::json::object() : j; }

}  // namespace reach::db::detail

namespace reach::db {

// The type each store_*.cpp declares its tables' columns with.
using detail::Columns;

struct Store::Impl {
  using Clock = std::chrono::steady_clock;
  static constexpr std::size_t kMaxLatencies = 4096;  // /metrics scrapes far more often than this fills

  explicit Impl(std::unique_ptr<detail::Connection> c) : conn(std::move(c)) {}

  std::unique_ptr<detail::Connection> conn;  // declared before the cache: statements go first
  std::unordered_map<std::string, std::unique_ptr<detail::Statement>> cache;
  std::mutex mu;  // one connection, one user at a time
  OpenReport report;
  std::deque<double> latencies_s;
  std::string server_id;  // StoreOptions::server_id
  // The owner a new session, calibration or experiment row names.
  std::optional<std::string> owner() const { return server_id.empty() ? std::nullopt : std::optional(server_id); }

  // A cached statement, reset for a new use; the guard releases it again when the use ends.
  // Moving hands the use on; it is never copied, so the statement is released exactly once.
  class Use {
  public:
    explicit Use(detail::Statement& s) : s_(&s) {}
    Use(Use&& o) noexcept : s_(std::exchange(o.s_, nullptr)) {}
    Use(const Use&) = delete;
    Use& operator=(const Use&) = delete;
    Use& operator=(Use&&) = delete;
    ~Use() {
      if (s_) s_->release();
    }
    detail::Statement* operator->() { return s_; }
    detail::Statement& operator*() { return *s_; }

  private:
    detail::Statement* s_;
  };
  Use q(const std::string& sql, std::string_view op) {
    auto it = cache.find(sql);
    if (it == cache.end()) it = cache.emplace(sql, conn->prepare(sql, op)).first;
    return Use{it->second->reset(op)};
  }

  // A write transaction: rolled back unless committed; the commit records its latency.
  class Tx {
  public:
    Tx(Impl& im, std::string_view op) : im_(im), op_(op), t0_(Clock::now()) { im_.conn->begin(op_); }
    ~Tx() {
      if (!done_) im_.conn->rollback();
    }
    void commit() {
      im_.conn->commit(op_);
      done_ = true;
      im_.latencies_s.push_back(std::chrono::duration<double>(Clock::now() - t0_).count());
      if (im_.latencies_s.size() > kMaxLatencies) im_.latencies_s.pop_front();
    }
    Tx(const Tx&) = delete;
    Tx& operator=(const Tx&) = delete;

  private:
    Impl& im_;
    std::string op_;
    Clock::time_point t0_;
    bool done_ = false;
  };

  // f() inside one write transaction, under the mutex; committed when f returns.
  template <class F> auto write(std::string_view op, F&& f) {
    std::lock_guard lk(mu);
    Tx tx(*this, op);
    if constexpr (std::is_void_v<decltype(f())>) {
      f();
      tx.commit();
    } else {
      auto out = f();
      tx.commit();
      return out;
    }
  }
  // The lock the migrations take (PostgreSQL: an advisory lock across servers; SQLite's
  // BEGIN IMMEDIATE serialises writers anyway), held while it lives.
  class SharedLock {
  public:
    explicit SharedLock(detail::Connection& c) : c_(c) { c_.lock_migrations(); }
    ~SharedLock() { c_.unlock_migrations(); }
    SharedLock(const SharedLock&) = delete;
    SharedLock& operator=(const SharedLock&) = delete;

  private:
    detail::Connection& c_;
  };
  // write() under that lock too: for a check-then-insert that must happen once among servers.
  template <class F> auto write_once_among_servers(std::string_view op, F&& f) {
    std::lock_guard lk(mu);
    SharedLock shared(*conn);
    Tx tx(*this, op);
    auto out = f();
    tx.commit();
    return out;
  }
  // f() under the mutex, outside any transaction.
  template <class F> auto read(F&& f) {
    std::lock_guard lk(mu);
    return f();
  }

  std::int64_t changes() const { return conn->changes(); }
  // db.not_found unless the last UPDATE touched a row.
  void require_changed(std::string_view op, std::string_view what, std::int64_t id) const {
    if (changes() == 0) throw DbError("not_found", std::string(op) + ": no " + std::string(what) + " " + std::to_string(id));
  }

  template <class T> std::vector<T> all(Use&& u, const detail::Columns<T>& cols) {
    std::vector<T> out;
    while (u->step()) out.push_back(detail::read_row(*u, cols));
    return out;
  }
  template <class T> std::optional<T> one(Use&& u, const detail::Columns<T>& cols) {
    if (!u->step()) return std::nullopt;
    return detail::read_row(*u, cols);
  }
  // The row of table with this id (the first column is the id).
  template <class T> std::optional<T> by_id(const detail::Columns<T>& cols, std::string_view table, std::int64_t id) {
    return one_with(cols, table, "WHERE id = ?1", id, table);
  }
  // The rows of table that `rest` (a WHERE clause on ?1, then the order) selects for key: all
  // of them, or the first.
  template <class T>
  Use keyed(const detail::Columns<T>& cols, std::string_view table, std::string_view rest, std::int64_t key,
            std::string_view op) {
    Use u = q(detail::select_sql(cols, table, rest), op);
    u->bind(1, key);
    return u;
  }
  template <class T>
  std::vector<T> all_with(const detail::Columns<T>& cols, std::string_view table, std::string_view rest,
                          std::int64_t key, std::string_view op) {
    return all(keyed(cols, table, rest, key, op), cols);
  }
  template <class T>
  std::optional<T> one_with(const detail::Columns<T>& cols, std::string_view table, std::string_view rest,
                            std::int64_t key, std::string_view op) {
    return one(keyed(cols, table, rest, key, op), cols);
  }
  // One more than asked is fetched to know whether there is a next page.
  template <class T>
  Page<T> page(Use&& u, const PageRequest& p, int limit_param, const detail::Columns<T>& cols) {
    u->bind(limit_param, p.limit + 1);
    Page<T> out;
    out.items = all(std::move(u), cols);
    if (static_cast<int>(out.items.size()) > p.limit) {
      out.items.pop_back();
      out.next = out.items.back().id;
    }
    return out;
  }
  // A page of table by id, within `column = value` when a value is given. Only a given filter
  // appears in the SQL ("?1 IS NULL OR ..." would keep the index unused), so each form is its
  // own cached statement.
  template <class T>
  Page<T> list(const detail::Columns<T>& cols, std::string_view table, const PageRequest& p,
               const char* column = nullptr, std::optional<std::int64_t> value = std::nullopt) {
    detail::check_page(p);
    const std::string filter = value ? std::string(column) + " = ?1 AND " : "";
    std::lock_guard lk(mu);
    auto u = q(detail::select_sql(cols, table, "WHERE " + filter + "id > ?2 ORDER BY id LIMIT ?3"), table);
    if (value) u->bind(1, *value);
    u->bind(2, p.after_id);
    return page(std::move(u), p, 3, cols);
  }
  // Inserts every column but the first (the id the database assigns) and reads the row back.
  template <class T> T insert(std::string_view table, const detail::Columns<T>& cols, const T& row, std::string_view op) {
    auto u = q(detail::insert_sql(table, cols, 1, true), op);
    detail::bind_row(*u, cols, row, 1);
    u->step();
    T out = detail::read_row(*u, cols);
    u->run();
    return out;
  }

  // The progress of a job of `table` (a calibration or an experiment); db.not_found when unknown.
  void update_progress(const char* table, const char* what, std::int64_t id, const nlohmann::json& progress,
                       std::string_view op);
  Event insert_event(const Event& e, std::string_view op);
  void insert_steps(const std::vector<Step>& steps);
  int read_schema_version();
  void migrate(const std::string& target, const StoreOptions& o);
  // Ends what was left running by the servers `owned` selects: an SQL condition on a sessions,
  // calibrations or experiments row's owner column, with ?9 the owner when given ("": every
  // row). Inside the caller's transaction; err is the error the ended rows carry.
  Recovery end_left_running(const std::string& owned, const std::optional<std::string>& owner, const nlohmann::json& err);
  // At open: what this server (or, without a server id, any server) left running, and what no
  // registered server owns.
  void recover_at_open();
};

}  // namespace reach::db
