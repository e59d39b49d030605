#include "reach/db/store.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <deque>
#include <initializer_list>
#include <limits>
#include <mutex>
#include <unordered_map>

#include "migrations.hpp"
#include "sqlite.hpp"

namespace reach::db {

using detail::Statement;
using Clock = std::chrono::steady_clock;

std::string utc_now() {
  const auto now = std::chrono::system_clock::now();
  const auto secs = std::chrono::time_point_cast<std::chrono::seconds>(now);
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(now - secs).count();
  const std::time_t t = std::chrono::system_clock::to_time_t(secs);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[40];
  const std::size_t n = std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  std::snprintf(buf + n, sizeof buf - n, ".%03dZ", static_cast<int>(ms));
  return buf;
}

namespace {

constexpr std::size_t kMaxLatencies = 4096;  // /metrics scrapes far more often than this fills

void require_one_of(std::string_view param, const std::string& v, std::initializer_list<const char*> allowed) {
  std::string list;
  for (const char* a : allowed) {
    if (v == a) return;
    if (!list.empty()) list += '|';
    list += a;
  }
  throw InvalidArgument(param, v, list);
}

void check_page(const PageRequest& p) {
  require_within("limit", p.limit, 1, 500);
  require(p.after_id >= 0, "after_id", std::to_string(p.after_id), ">= 0");
}

double nan_if_null(const Statement& s, int col) {
  return s.is_null(col) ? std::numeric_limits<double>::quiet_NaN() : s.f64(col);
}

// Column lists and their readers, in the same order.
const char* const kSubjectCols = "id, code, notes, created_utc, updated_utc";
Subject read_subject(const Statement& s) {
  return {s.i64(0), s.text(1), s.text(2), s.text(3), s.text(4)};
}

const char* const kTokenCols = "id, role, label, salt_hex, hash_hex, created_utc, revoked_utc";
Token read_token(const Statement& s) {
  return {s.i64(0), s.text(1), s.text(2), s.text(3), s.text(4), s.text(5), s.opt_text(6)};
}

const char* const kRecordingCols =
    "id, subject_id, origin, format, path, bytes, sha256_hex, srate_hz, n_channels, n_samples, meta, created_utc";
Recording read_recording(const Statement& s) {
  Recording r;
  r.id = s.i64(0);
  r.subject_id = s.i64(1);
  r.origin = s.text(2);
  r.format = s.text(3);
  r.path = s.text(4);
  r.bytes = s.i64(5);
  r.sha256_hex = s.text(6);
  r.srate_hz = s.f64(7);
  r.n_channels = s.i32(8);
  r.n_samples = s.i64(9);
  r.meta = s.json(10);
  r.created_utc = s.text(11);
  return r;
}

const char* const kCalibrationCols =
    "id, subject_id, status, request, progress, report, model_id, recording_id, error, created_utc, finished_utc";
Calibration read_calibration(const Statement& s) {
  Calibration c;
  c.id = s.i64(0);
  c.subject_id = s.i64(1);
  c.status = s.text(2);
  c.request = s.json(3);
  c.progress = s.json(4);
  c.report = s.json(5);
  c.model_id = s.opt_i64(6);
  c.recording_id = s.opt_i64(7);
  c.error = s.json(8);
  c.created_utc = s.text(9);
  c.finished_utc = s.opt_text(10);
  return c;
}

const char* const kExperimentCols = "id, status, request, progress, summary, error, created_utc, finished_utc";
Experiment read_experiment(const Statement& s) {
  Experiment e;
  e.id = s.i64(0);
  e.status = s.text(1);
  e.request = s.json(2);
  e.progress = s.json(3);
  e.summary = s.json(4);
  e.error = s.json(5);
  e.created_utc = s.text(6);
  e.finished_utc = s.opt_text(7);
  return e;
}

const char* const kModelCols = "id, subject_id, version, active, calibration_id, model, created_utc";
Model read_model(const Statement& s) {
  Model m;
  m.id = s.i64(0);
  m.subject_id = s.i64(1);
  m.version = s.i32(2);
  m.active = s.i64(3) != 0;
  m.calibration_id = s.opt_i64(4);
  m.model = s.json(5);
  m.created_utc = s.text(6);
  return m;
}

const char* const kSessionCols =
    "id, subject_id, model_id, state, config, error, created_utc, started_utc, ended_utc, recording_id";
Session read_session(const Statement& s) {
  Session x;
  x.id = s.i64(0);
  x.subject_id = s.i64(1);
  x.model_id = s.opt_i64(2);
  x.state = s.text(3);
  x.config = s.json(4);
  x.error = s.json(5);
  x.created_utc = s.text(6);
  x.started_utc = s.opt_text(7);
  x.ended_utc = s.opt_text(8);
  x.recording_id = s.opt_i64(9);
  return x;
}

const char* const kTrialCols =
    "id, session_id, subject_id, method, task, trial_index, attempt, status, targets, metrics, "
    "start_t_s, end_t_s, created_utc";
Trial read_trial(const Statement& s) {
  Trial t;
  t.id = s.i64(0);
  t.session_id = s.i64(1);
  t.subject_id = s.i64(2);
  t.method = s.text(3);
  t.task = s.text(4);
  t.index = s.i32(5);
  t.attempt = s.i32(6);
  t.status = s.text(7);
  t.targets = s.json(8);
  t.metrics = s.json(9);
  t.start_t_s = s.f64(10);
  t.end_t_s = s.opt_f64(11);
  t.created_utc = s.text(12);
  return t;
}

// Every column of a step: trial_id, k, then core::step_fields() in its order.
const std::string& step_cols() {
  static const std::string cols = [] {
    std::string c = "trial_id, k";
    for (const auto& f : core::step_fields()) c += std::string(", ") + f.name;
    return c;
  }();
  return cols;
}
Step read_step(const Statement& s) {
  Step x;
  x.trial_id = s.i64(0);
  x.k = s.i32(1);
  int col = 2;
  for (const auto& f : core::step_fields()) {
    if (f.integer) {
      x.*f.integer = s.i32(col);
    } else if (f.real) {
      x.*f.real = nan_if_null(s, col);
    } else {
      for (const auto& v : s.json(col))  // JSON has no NaN: null
        (x.*f.values).push_back(v.is_number() ? v.get<double>() : std::numeric_limits<double>::quiet_NaN());
    }
    ++col;
  }
  return x;
}

const char* const kFrameCols = "session_id, refresh_hz, frames, dropped, intervals_ms, created_utc";
FrameReport read_frame(const Statement& s) {
  return {s.i64(0), s.f64(1), s.i64(2), s.i64(3), s.json(4), s.text(5)};
}

const char* const kEventCols = "id, session_id, level, kind, message, data, created_utc";
Event read_event(const Statement& s) {
  return {s.i64(0), s.opt_i64(1), s.text(2), s.text(3), s.text(4), s.json(5), s.text(6)};
}

std::string cat(std::initializer_list<std::string_view> parts) {
  std::string out;
  for (auto p : parts) out += p;
  return out;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
struct Store::Impl {
  explicit Impl(const std::string& path) : conn(path) {}

  detail::Connection conn;  // declared before the cache: statements are finalized first
  std::unordered_map<std::string, std::unique_ptr<Statement>> cache;
  std::mutex mu;            // one connection, one user at a time
  OpenReport report;
  std::deque<double> latencies_s;

  // A cached statement, reset for a new use; the guard resets it again when the use ends.
  struct Use {
    Statement& s;
    ~Use() { s.release(); }
    Statement* operator->() { return &s; }
    Statement& operator*() { return s; }
  };
  Use q(const std::string& sql, std::string_view op) {
    auto it = cache.find(sql);
    if (it == cache.end()) it = cache.emplace(sql, std::make_unique<Statement>(conn.get(), sql, op)).first;
    return Use{it->second->reset(op)};
  }

  // BEGIN IMMEDIATE takes the write lock up front, so a busy database fails at the start
  // rather than half way. Rolls back unless committed; the commit records the latency.
  class Tx {
  public:
    Tx(Impl& im, std::string_view op) : im_(im), op_(op), t0_(Clock::now()) {
      im_.q("BEGIN IMMEDIATE", op_)->run();
    }
    ~Tx() {
      if (!done_ && !sqlite3_get_autocommit(im_.conn.get())) {
        try {
          im_.q("ROLLBACK", op_)->run();
        } catch (...) {  // nothing more to do: SQLite rolls back on close
        }
      }
    }
    void commit() {
      im_.q("COMMIT", op_)->run();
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

  int changes() const { return sqlite3_changes(conn.get()); }

  template <class T, class Read>
  Page<T> page(Use&& u, const PageRequest& p, int limit_param, Read read, std::int64_t T::*id) {
    u->bind(limit_param, p.limit + 1);  // one more than asked: is there a next page?
    Page<T> out;
    while (u->step()) out.items.push_back(read(*u));
    if (static_cast<int>(out.items.size()) > p.limit) {
      out.items.pop_back();
      out.next = out.items.back().*id;
    }
    return out;
  }

  template <class T, class Read>
  std::optional<T> one(const std::string& sql, std::string_view op, std::int64_t id, Read read) {
    auto u = q(sql, op);
    u->bind(1, id);
    if (!u->step()) return std::nullopt;
    return read(*u);
  }

  std::optional<Subject> subject(std::int64_t id) {
    return one<Subject>(cat({"SELECT ", kSubjectCols, " FROM subjects WHERE id = ?1"}), "subject", id, read_subject);
  }
  std::optional<Model> model(std::int64_t id) {
    return one<Model>(cat({"SELECT ", kModelCols, " FROM models WHERE id = ?1"}), "model", id, read_model);
  }

  void insert_step(const Step& x) {
    static const std::string sql = [] {
      std::string v = "?1";
      const std::size_t n = 2 + core::step_fields().size();
      for (std::size_t i = 2; i <= n; ++i) v += ", ?" + std::to_string(i);
      return cat({"INSERT INTO steps (", step_cols(), ") VALUES (", v, ")"});
    }();
    auto u = q(sql, "insert_steps");
    u->bind(1, x.trial_id).bind(2, x.k);
    int i = 3;
    for (const auto& f : core::step_fields()) {
      if (f.integer) u->bind(i, x.*f.integer);
      else if (f.values) u->bind(i, nlohmann::json(x.*f.values));
      else if (std::isnan(x.*f.real)) u->bind_null(i);  // SQLite keeps NaN as NULL
      else u->bind(i, x.*f.real);
      ++i;
    }
    u->run();
  }

  Event insert_event(const Event& e, std::string_view op) {
    require_one_of("level", e.level, {"info", "warning", "error"});
    auto u = q(cat({"INSERT INTO events (session_id, level, kind, message, data, created_utc) "
                    "VALUES (?1, ?2, ?3, ?4, ?5, ?6) RETURNING ", kEventCols}),
               op);
    u->bind(1, e.session_id).bind(2, e.level).bind(3, e.kind).bind(4, e.message)
        .bind(5, e.data.is_null() ? nlohmann::json::object() : e.data).bind(6, utc_now());
    u->step();
    Event out = read_event(*u);
    u->run();
    return out;
  }

  void open_and_migrate(const std::string& path, const StoreOptions& o);
  void recover();
};

// ---------------------------------------------------------------------------------------------
Store::Store() = default;
Store::~Store() = default;

std::unique_ptr<Store> Store::open(const std::filesystem::path& file) { return open(file, StoreOptions{}); }

int Store::newest_migration() {
  const auto ms = detail::embedded_migrations();
  return ms.empty() ? 0 : ms.back().version;
}

void Store::Impl::open_and_migrate(const std::string& path, const StoreOptions& o) {
  try {
    sqlite3_busy_timeout(conn.get(), o.busy_timeout_ms);
    // WAL: readers never block the writer; NORMAL sync is durable across application
    // crashes in WAL mode (a power cut may lose the last transactions, never corrupt).
    conn.exec("PRAGMA journal_mode = WAL; PRAGMA synchronous = NORMAL; PRAGMA foreign_keys = ON;",
              "open_pragmas");
    conn.exec("CREATE TABLE IF NOT EXISTS schema_version ("
              " version INTEGER PRIMARY KEY, name TEXT NOT NULL, applied_utc TEXT NOT NULL)",
              "create_schema_version");
  } catch (const DbError& e) {
    throw DbError("open_failed", "open " + path + ": " + e.what());
  }

  const auto migrations = o.migrations_dir.empty() ? detail::embedded_migrations()
                                                   : detail::migrations_from_dir(o.migrations_dir);
  const int newest = migrations.empty() ? 0 : migrations.back().version;
  {
    auto u = q("SELECT COALESCE(MAX(version), 0) FROM schema_version", "schema_version");
    u->step();
    report.schema_version_before = u->i32(0);
  }
  if (report.schema_version_before > newest)
    throw DbError("migration_failed", "database " + path + " is at schema version " +
                                          std::to_string(report.schema_version_before) +
                                          ", newer than this program's newest migration " +
                                          std::to_string(newest));
  report.schema_version = report.schema_version_before;
  for (const auto& m : migrations) {
    if (m.version <= report.schema_version) continue;
    try {
      Tx tx(*this, "migration " + m.name);
      conn.exec(m.sql, "migration " + m.name);
      q("INSERT INTO schema_version (version, name, applied_utc) VALUES (?1, ?2, ?3)", "migration " + m.name)
          ->bind(1, m.version).bind(2, m.name).bind(3, utc_now()).run();
      tx.commit();
    } catch (const DbError& e) {
      throw DbError("migration_failed", "migration " + m.name + " (from version " +
                                            std::to_string(report.schema_version) + "): " + e.what());
    }
    report.schema_version = m.version;
  }
  latencies_s.clear();  // the migrations are not the service's write latency
}

void Store::Impl::recover() {
  // What a crash (or kill) left running cannot be resumed: mark it, keep its data.
  Tx tx(*this, "recover");
  const std::string now = utc_now();
  // Step t_s is trial time; the trial's times are session time.
  q("UPDATE trials SET status = 'aborted', end_t_s = start_t_s + COALESCE("
    " (SELECT t_s FROM steps WHERE steps.trial_id = trials.id ORDER BY k DESC LIMIT 1), 0)"
    " WHERE status = 'running'",
    "recover_trials")
      ->run();
  report.trials_aborted = changes();
  const nlohmann::json err = {{"code", "server.restarted"},
                              {"message", "the server stopped while this ran; it was ended at the restart"}};
  q("UPDATE sessions SET state = 'aborted', ended_utc = ?1, error = COALESCE(error, ?2)"
    " WHERE state IN ('running', 'paused') OR (state = 'created' AND started_utc IS NOT NULL)",
    "recover_sessions")
      ->bind(1, now).bind(2, err).run();
  report.sessions_aborted = changes();
  q("UPDATE calibrations SET status = 'failed', finished_utc = ?1, error = ?2 WHERE status = 'running'",
    "recover_calibrations")
      ->bind(1, now).bind(2, err).run();
  report.calibrations_failed = changes();
  q("UPDATE experiments SET status = 'failed', finished_utc = ?1, error = ?2 WHERE status = 'running'",
    "recover_experiments")
      ->bind(1, now).bind(2, err).run();
  report.experiments_failed = changes();
  tx.commit();
  latencies_s.clear();
}

std::unique_ptr<Store> Store::open(const std::filesystem::path& file, const StoreOptions& options) {
  if (file.has_parent_path()) {
    std::error_code ec;
    std::filesystem::create_directories(file.parent_path(), ec);
    if (ec) throw DbError("open_failed", "create directory " + file.parent_path().string() + ": " + ec.message());
  }
  std::unique_ptr<Store> s(new Store());
  s->impl_ = std::make_unique<Impl>(file.string());
  s->impl_->open_and_migrate(file.string(), options);
  s->impl_->recover();
  return s;
}

std::unique_ptr<Store> Store::open_read_only(const std::filesystem::path& file, const StoreOptions& options) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec))
    throw DbError("open_failed", "open " + file.string() + ": no such database file");
  std::unique_ptr<Store> s(new Store());
  s->impl_ = std::make_unique<Impl>(file.string());
  Impl& im = *s->impl_;
  try {
    sqlite3_busy_timeout(im.conn.get(), options.busy_timeout_ms);
    im.conn.exec("PRAGMA query_only = 1; PRAGMA foreign_keys = ON;", "open_pragmas");
  } catch (const DbError& e) {
    throw DbError("open_failed", "open " + file.string() + ": " + e.what());
  }
  int version = 0;
  try {
    auto u = im.q("SELECT COALESCE(MAX(version), 0) FROM schema_version", "schema_version");
    u->step();
    version = u->i32(0);
  } catch (const DbError& e) {
    throw DbError("schema_mismatch", file.string() + " has no schema_version table: not a reach database (" + e.what() + ")");
  }
  int newest = newest_migration();
  if (!options.migrations_dir.empty()) {
    const auto ms = detail::migrations_from_dir(options.migrations_dir);
    newest = ms.empty() ? 0 : ms.back().version;
  }
  if (version != newest)
    throw DbError("schema_mismatch", file.string() + " is at schema version " + std::to_string(version) +
                                         "; this program reads version " + std::to_string(newest) +
                                         " (open it once with `reach serve` to migrate)");
  im.report.schema_version_before = im.report.schema_version = version;
  return s;
}

const OpenReport& Store::open_report() const { return impl_->report; }
int Store::schema_version() const { return impl_->report.schema_version; }

std::string Store::integrity_check() {
  std::lock_guard lk(impl_->mu);
  auto u = impl_->q("PRAGMA integrity_check", "integrity_check");
  std::string out;
  while (u->step()) {
    if (!out.empty()) out += '\n';
    out += u->text(0);
  }
  return out;
}

void Store::set_read_only(bool on) {
  std::lock_guard lk(impl_->mu);
  impl_->q(on ? "PRAGMA query_only = 1" : "PRAGMA query_only = 0", "set_read_only")->run();
}

std::vector<double> Store::take_write_latencies_s() {
  std::lock_guard lk(impl_->mu);
  std::vector<double> out(impl_->latencies_s.begin(), impl_->latencies_s.end());
  impl_->latencies_s.clear();
  return out;
}

// --- subjects ---------------------------------------------------------------------------------
Subject Store::insert_subject(const std::string& code, const std::string& notes) {
  require(!code.empty(), "code", "\"\"", "a non-empty code");
  std::lock_guard lk(impl_->mu);
  Impl::Tx tx(*impl_, "insert_subject");
  const std::string now = utc_now();
  auto u = impl_->q(cat({"INSERT INTO subjects (code, notes, created_utc, updated_utc) VALUES (?1, ?2, ?3, ?3)"
                         " RETURNING ", kSubjectCols}),
                    "insert_subject");
  u->bind(1, code).bind(2, notes).bind(3, now);
  u->step();
  Subject out = read_subject(*u);
  u->run();
  tx.commit();
  return out;
}

std::optional<Subject> Store::subject(std::int64_t id) {
  std::lock_guard lk(impl_->mu);
  return impl_->subject(id);
}

Page<Subject> Store::subjects(const PageRequest& page) {
  check_page(page);
  std::lock_guard lk(impl_->mu);
  auto u = impl_->q(cat({"SELECT ", kSubjectCols, " FROM subjects WHERE id > ?1 ORDER BY id LIMIT ?2"}), "subjects");
  u->bind(1, page.after_id);
  return impl_->page<Subject>(std::move(u), page, 2, read_subject, &Subject::id);
}

std::optional<Subject> Store::update_subject(std::int64_t id, const std::optional<std::string>& code,
                                             const std::optional<std::string>& notes) {
  if (code) require(!code->empty(), "code", "\"\"", "a non-empty code");
  std::lock_guard lk(impl_->mu);
  Impl::Tx tx(*impl_, "update_subject");
  impl_->q("UPDATE subjects SET code = COALESCE(?2, code), notes = COALESCE(?3, notes), updated_utc = ?4"
           " WHERE id = ?1",
           "update_subject")
      ->bind(1, id).bind(2, code).bind(3, notes).bind(4, utc_now()).run();
  if (impl_->changes() == 0) return std::nullopt;
  auto out = impl_->subject(id);
  tx.commit();
  return out;
}

bool Store::delete_subject(std::int64_t id) {
  std::lock_guard lk(impl_->mu);
  Impl::Tx tx(*impl_, "delete_subject");
  impl_->q("DELETE FROM subjects WHERE id = ?1", "delete_subject")->bind(1, id).run();  // cascades
  const bool found = impl_->changes() > 0;
  tx.commit();
  return found;
}

// --- tokens -----------------------------------------------------------------------------------
Token Store::insert_token(const std::string& role, const std::string& label, const std::string& salt_hex,
                          const std::string& hash_hex) {
  require_one_of("role", role, {"admin", "operator", "supervisor"});
  std::lock_guard lk(impl_->mu);
  Impl::Tx tx(*impl_, "insert_token");
  auto u = impl_->q(cat({"INSERT INTO tokens (role, label, salt_hex, hash_hex, created_utc)"
                         " VALUES (?1, ?2, ?3, ?4, ?5) RETURNING ", kTokenCols}),
                    "insert_token");
  u->bind(1, role).bind(2, label).bind(3, salt_hex).bind(4, hash_hex).bind(5, utc_now());
  u->step();
  Token out = read_token(*u);
  u->run();
  tx.commit();
  return out;
}

std::vector<Token> Store::active_tokens() {
  std::lock_guard lk(impl_->mu);
  auto u = impl_->q(cat({"SELECT ", kTokenCols, " FROM tokens WHERE revoked_utc IS NULL ORDER BY id"}),
                    "active_tokens");
  std::vector<Token> out;
  while (u->step()) out.push_back(read_token(*u));
  return out;
}

Page<Token> Store::tokens(const PageRequest& page) {
  check_page(page);
  std::lock_guard lk(impl_->mu);
  auto u = impl_->q(cat({"SELECT ", kTokenCols, " FROM tokens WHERE id > ?1 ORDER BY id LIMIT ?2"}), "tokens");
  u->bind(1, page.after_id);
  return impl_->page<Token>(std::move(u), page, 2, read_token, &Token::id);
}

bool Store::revoke_token(std::int64_t id) {
  std::lock_guard lk(impl_->mu);
  Impl::Tx tx(*impl_, "revoke_token");
  impl_->q("UPDATE tokens SET revoked_utc = ?2 WHERE id = ?1 AND revoked_utc IS NULL", "revoke_token")
      ->bind(1, id).bind(2, utc_now()).run();
  const bool done = impl_->changes() > 0;
  tx.commit();
  return done;
}

// --- recordings -------------------------------------------------------------------------------
Recording Store::insert_recording(const Recording& r) {
  require_one_of("origin", r.origin, {"calibration", "upload", "session"});
  std::lock_guard lk(impl_->mu);
  Impl::Tx tx(*impl_, "insert_recording");
  auto u = impl_->q(cat({"INSERT INTO recordings (subject_id, origin, format, path, bytes, sha256_hex, srate_hz,"
                         " n_channels, n_samples, meta, created_utc)"
                         " VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11) RETURNING ", kRecordingCols}),
                    "insert_recording");
  u->bind(1, r.subject_id).bind(2, r.origin).bind(3, r.format).bind(4, r.path).bind(5, r.bytes)
      .bind(6, r.sha256_hex).bind(7, r.srate_hz).bind(8, r.n_channels).bind(9, r.n_samples)
      .bind(10, r.meta.is_null() ? nlohmann::json::object() : r.meta).bind(11, utc_now());
  u->step();
  Recording out = read_recording(*u);
  u->run();
  tx.commit();
  return out;
}

void Store::finish_recording(const Recording& r) {
  std::lock_guard lk(impl_->mu);
  Impl::Tx tx(*impl_, "finish_recording");
  impl_->q("UPDATE recordings SET bytes = ?2, sha256_hex = ?3, n_samples = ?4, meta = ?5 WHERE id = ?1", "finish_recording")
      ->bind(1, r.id).bind(2, r.bytes).bind(3, r.sha256_hex).bind(4, r.n_samples)
      .bind(5, r.meta.is_null() ? nlohmann::json::object() : r.meta).run();
  tx.commit();
}

bool Store::delete_recording(std::int64_t id) {
  std::lock_guard lk(impl_->mu);
  Impl::Tx tx(*impl_, "delete_recording");
  auto u = impl_->q("DELETE FROM recordings WHERE id = ?1", "delete_recording");
  u->bind(1, id).run();
  const bool deleted = sqlite3_changes(impl_->conn.get()) > 0;
  tx.commit();
  return deleted;
}

std::int64_t Store::recordings_bytes() {
  std::lock_guard lk(impl_->mu);
  auto u = impl_->q("SELECT COALESCE(SUM(bytes), 0) FROM recordings", "recordings_bytes");
  u->step();
  const std::int64_t n = u->i64(0);
  u->run();
  return n;
}

std::vector<Recording> Store::unfinished_recordings() {
  std::lock_guard lk(impl_->mu);
  auto u = impl_->q(cat({"SELECT ", kRecordingCols, " FROM recordings WHERE json_extract(meta, '$.status') = 'recording' ORDER BY id"}),
                    "unfinished_recordings");
  std::vector<Recording> out;
  while (u->step()) out.push_back(read_recording(*u));
  return out;
}

void Store::set_session_recording(std::int64_t session_id, std::int64_t recording_id) {
  std::lock_guard lk(impl_->mu);
  Impl::Tx tx(*impl_, "set_session_recording");
  impl_->q("UPDATE sessions SET recording_id = ?2 WHERE id = ?1", "set_session_recording")
      ->bind(1, session_id).bind(2, recording_id).run();
  tx.commit();
}

std::optional<Recording> Store::recording(std::int64_t id) {
  std::lock_guard lk(impl_->mu);
  return impl_->one<Recording>(cat({"SELECT ", kRecordingCols, " FROM recordings WHERE id = ?1"}), "recording", id,
                               read_recording);
}

Page<Recording> Store::recordings(std::int64_t subject_id, const PageRequest& page) {
  check_page(page);
  std::lock_guard lk(impl_->mu);
  auto u = impl_->q(cat({"SELECT ", kRecordingCols,
                         " FROM recordings WHERE subject_id = ?1 AND id > ?2 ORDER BY id LIMIT ?3"}),
                    "recordings");
  u->bind(1, subject_id).bind(2, page.after_id);
  return impl_->page<Recording>(std::move(u), page, 3, read_recording, &Recording::id);
}

// --- calibrations -----------------------------------------------------------------------------
Calibration Store::insert_calibration(std::int64_t subject_id, const nlohmann::json& request) {
  std::lock_guard lk(impl_->mu);
  Impl::Tx tx(*impl_, "insert_calibration");
  auto u = impl_->q(cat({"INSERT INTO calibrations (subject_id, status, request, progress, created_utc)"
                         " VALUES (?1, 'running', ?2, '{}', ?3) RETURNING ", kCalibrationCols}),
                    "insert_calibration");
  u->bind(1, subject_id).bind(2, request.is_null() ? nlohmann::json::object() : request).bind(3, utc_now());
  u->step();
  Calibration out = read_calibration(*u);
  u->run();
  tx.commit();
  return out;
}

std::optional<Calibration> Store::calibration(std::int64_t id) {
  std::lock_guard lk(impl_->mu);
  return impl_->one<Calibration>(cat({"SELECT ", kCalibrationCols, " FROM calibrations WHERE id = ?1"}),
                                 "calibration", id, read_calibration);
}

Page<Calibration> Store::calibrations(std::int64_t subject_id, const PageRequest& page) {
  check_page(page);
  std::lock_guard lk(impl_->mu);
  auto u = impl_->q(cat({"SELECT ", kCalibrationCols,
                         " FROM calibrations WHERE subject_id = ?1 AND id > ?2 ORDER BY id LIMIT ?3"}),
                    "calibrations");
  u->bind(1, subject_id).bind(2, page.after_id);
  return impl_->page<Calibration>(std::move(u), page, 3, read_calibration, &Calibration::id);
}

void Store::update_calibration_progress(std::int64_t id, const nlohmann::json& progress) {
  std::lock_guard lk(impl_->mu);
  Impl::Tx tx(*impl_, "update_calibration_progress");
  impl_->q("UPDATE calibrations SET progress = ?2 WHERE id = ?1", "update_calibration_progress")
      ->bind(1, id).bind(2, progress.is_null() ? nlohmann::json::object() : progress).run();
  if (impl_->changes() == 0)
    throw DbError("not_found", "update_calibration_progress: no calibration " + std::to_string(id));
  tx.commit();
}

void Store::finish_calibration(std::int64_t id, const std::string& status, const nlohmann::json& report,
                               std::optional<std::int64_t> model_id, std::optional<std::int64_t> recording_id,
                               const nlohmann::json& error) {
  require_one_of("status", status, {"done", "failed"});
  std::lock_guard lk(impl_->mu);
  Impl::Tx tx(*impl_, "finish_calibration");
  impl_->q("UPDATE calibrations SET status = ?2, report = ?3, model_id = ?4, recording_id = ?5, error = ?6,"
           " finished_utc = ?7 WHERE id = ?1",
           "finish_calibration")
      ->bind(1, id).bind(2, status).bind(3, report).bind(4, model_id).bind(5, recording_id).bind(6, error)
      .bind(7, utc_now()).run();
  if (impl_->changes() == 0) throw DbError("not_found", "finish_calibration: no calibration " + std::to_string(id));
  tx.commit();
}

// --- experiments ------------------------------------------------------------------------------
Experiment Store::insert_experiment(const nlohmann::json& request) {
  std::lock_guard lk(impl_->mu);
  Impl::Tx tx(*impl_, "insert_experiment");
  auto u = impl_->q(cat({"INSERT INTO experiments (status, request, progress, created_utc)"
                         " VALUES ('running', ?1, '{}', ?2) RETURNING ", kExperimentCols}),
                    "insert_experiment");
  u->bind(1, request.is_null() ? nlohmann::json::object() : request).bind(2, utc_now());
  u->step();
  Experiment out = read_experiment(*u);
  u->run();
  tx.commit();
  return out;
}

std::optional<Experiment> Store::experiment(std::int64_t id) {
  std::lock_guard lk(impl_->mu);
  return impl_->one<Experiment>(cat({"SELECT ", kExperimentCols, " FROM experiments WHERE id = ?1"}), "experiment", id,
                                read_experiment);
}

Page<Experiment> Store::experiments(const PageRequest& page) {
  check_page(page);
  std::lock_guard lk(impl_->mu);
  auto u = impl_->q(cat({"SELECT ", kExperimentCols, " FROM experiments WHERE id > ?1 ORDER BY id LIMIT ?2"}),
                    "experiments");
  u->bind(1, page.after_id);
  return impl_->page<Experiment>(std::move(u), page, 2, read_experiment, &Experiment::id);
}

void Store::update_experiment_progress(std::int64_t id, const nlohmann::json& progress) {
  std::lock_guard lk(impl_->mu);
  Impl::Tx tx(*impl_, "update_experiment_progress");
  impl_->q("UPDATE experiments SET progress = ?2 WHERE id = ?1", "update_experiment_progress")
      ->bind(1, id).bind(2, progress.is_null() ? nlohmann::json::object() : progress).run();
  if (impl_->changes() == 0) throw DbError("not_found", "update_experiment_progress: no experiment " + std::to_string(id));
  tx.commit();
}

void Store::finish_experiment(std::int64_t id, const std::string& status, const nlohmann::json& summary,
                              const nlohmann::json& error) {
  require_one_of("status", status, {"done", "failed"});
  std::lock_guard lk(impl_->mu);
  Impl::Tx tx(*impl_, "finish_experiment");
  impl_->q("UPDATE experiments SET status = ?2, summary = ?3, error = ?4, finished_utc = ?5 WHERE id = ?1",
           "finish_experiment")
      ->bind(1, id).bind(2, status).bind(3, summary).bind(4, error).bind(5, utc_now()).run();
  if (impl_->changes() == 0) throw DbError("not_found", "finish_experiment: no experiment " + std::to_string(id));
  tx.commit();
}

// --- models -----------------------------------------------------------------------------------
Model Store::insert_model(std::int64_t subject_id, std::optional<std::int64_t> calibration_id,
                          const nlohmann::json& model, bool activate) {
  std::lock_guard lk(impl_->mu);
  Impl::Tx tx(*impl_, "insert_model");
  int version = 1;
  {
    auto u = impl_->q("SELECT COALESCE(MAX(version), 0) + 1 FROM models WHERE subject_id = ?1", "insert_model");
    u->bind(1, subject_id);
    u->step();
    version = u->i32(0);
  }
  if (activate)
    impl_->q("UPDATE models SET active = 0 WHERE subject_id = ?1 AND active = 1", "insert_model")
        ->bind(1, subject_id).run();
  auto u = impl_->q(cat({"INSERT INTO models (subject_id, version, active, calibration_id, model, created_utc)"
                         " VALUES (?1, ?2, ?3, ?4, ?5, ?6) RETURNING ", kModelCols}),
                    "insert_model");
  u->bind(1, subject_id).bind(2, version).bind(3, activate ? 1 : 0).bind(4, calibration_id)
      .bind(5, std::string_view(model.dump())).bind(6, utc_now());
  u->step();
  Model out = read_model(*u);
  u->run();
  tx.commit();
  return out;
}

std::optional<Model> Store::model(std::int64_t id) {
  std::lock_guard lk(impl_->mu);
  return impl_->model(id);
}

std::vector<Model> Store::models(std::int64_t subject_id) {
  std::lock_guard lk(impl_->mu);
  auto u = impl_->q(cat({"SELECT ", kModelCols, " FROM models WHERE subject_id = ?1 ORDER BY version"}), "models");
  u->bind(1, subject_id);
  std::vector<Model> out;
  while (u->step()) out.push_back(read_model(*u));
  return out;
}

std::optional<Model> Store::active_model(std::int64_t subject_id) {
  std::lock_guard lk(impl_->mu);
  return impl_->one<Model>(cat({"SELECT ", kModelCols, " FROM models WHERE subject_id = ?1 AND active = 1"}),
                           "active_model", subject_id, read_model);
}

bool Store::activate_model(std::int64_t subject_id, std::int64_t model_id) {
  std::lock_guard lk(impl_->mu);
  Impl::Tx tx(*impl_, "activate_model");
  const auto m = impl_->model(model_id);
  if (!m || m->subject_id != subject_id) return false;
  impl_->q("UPDATE models SET active = 0 WHERE subject_id = ?1 AND active = 1 AND id <> ?2", "activate_model")
      ->bind(1, subject_id).bind(2, model_id).run();
  impl_->q("UPDATE models SET active = 1 WHERE id = ?1", "activate_model")->bind(1, model_id).run();
  tx.commit();
  return true;
}

// --- sessions ---------------------------------------------------------------------------------
Session Store::insert_session(std::int64_t subject_id, std::optional<std::int64_t> model_id,
                              const nlohmann::json& config) {
  std::lock_guard lk(impl_->mu);
  Impl::Tx tx(*impl_, "insert_session");
  auto u = impl_->q(cat({"INSERT INTO sessions (subject_id, model_id, state, config, created_utc)"
                         " VALUES (?1, ?2, 'created', ?3, ?4) RETURNING ", kSessionCols}),
                    "insert_session");
  u->bind(1, subject_id).bind(2, model_id).bind(3, config.is_null() ? nlohmann::json::object() : config)
      .bind(4, utc_now());
  u->step();
  Session out = read_session(*u);
  u->run();
  tx.commit();
  return out;
}

std::optional<Session> Store::session(std::int64_t id) {
  std::lock_guard lk(impl_->mu);
  return impl_->one<Session>(cat({"SELECT ", kSessionCols, " FROM sessions WHERE id = ?1"}), "session", id,
                             read_session);
}

Page<Session> Store::sessions(std::optional<std::int64_t> subject_id, const PageRequest& page) {
  check_page(page);
  std::lock_guard lk(impl_->mu);
  // Two statements rather than "?1 IS NULL OR ...", which would keep the index unused.
  auto u = impl_->q(cat({"SELECT ", kSessionCols, " FROM sessions WHERE ",
                         subject_id ? "subject_id = ?1 AND " : "", "id > ?2 ORDER BY id LIMIT ?3"}),
                    "sessions");
  if (subject_id) u->bind(1, *subject_id);
  u->bind(2, page.after_id);
  return impl_->page<Session>(std::move(u), page, 3, read_session, &Session::id);
}

void Store::set_session_state(std::int64_t id, const std::string& state, const nlohmann::json& error) {
  require_one_of("state", state, {"created", "running", "paused", "stopped", "finished", "aborted", "failed"});
  std::lock_guard lk(impl_->mu);
  Impl::Tx tx(*impl_, "set_session_state");
  impl_->q("UPDATE sessions SET state = ?2,"
           " started_utc = CASE WHEN ?2 = 'running' THEN COALESCE(started_utc, ?3) ELSE started_utc END,"
           " ended_utc = CASE WHEN ?2 IN ('stopped', 'finished', 'aborted', 'failed') THEN ?3 ELSE ended_utc END,"
           " error = COALESCE(?4, error) WHERE id = ?1",
           "set_session_state")
      ->bind(1, id).bind(2, state).bind(3, utc_now()).bind(4, error).run();
  if (impl_->changes() == 0) throw DbError("not_found", "set_session_state: no session " + std::to_string(id));
  tx.commit();
}

bool Store::subject_has_live_session(std::int64_t subject_id) {
  std::lock_guard lk(impl_->mu);
  auto u = impl_->q("SELECT EXISTS (SELECT 1 FROM sessions WHERE subject_id = ?1"
                    " AND state IN ('created', 'running', 'paused'))",
                    "subject_has_live_session");
  u->bind(1, subject_id);
  u->step();
  return u->i64(0) != 0;
}

// --- trials and steps -------------------------------------------------------------------------
Trial Store::insert_trial(const Trial& t) {
  require_one_of("method", t.method, {"proposed", "dav", "dv"});
  require_one_of("task", t.task, {"single", "multi"});
  require_one_of("status", t.status, {"running", "hit", "failed", "aborted"});
  std::lock_guard lk(impl_->mu);
  Impl::Tx tx(*impl_, "insert_trial");
  {
    // The trial's subject must be its session's, or delete_subject would leave strays.
    auto u = impl_->q("SELECT subject_id FROM sessions WHERE id = ?1", "insert_trial");
    u->bind(1, t.session_id);
    if (!u->step()) throw DbError("constraint", "insert_trial: no session " + std::to_string(t.session_id));
    if (u->i64(0) != t.subject_id)
      throw DbError("constraint", "insert_trial: session " + std::to_string(t.session_id) + " belongs to subject " +
                                      std::to_string(u->i64(0)) + ", not " + std::to_string(t.subject_id));
  }
  auto u = impl_->q(cat({"INSERT INTO trials (session_id, subject_id, method, task, trial_index, attempt, status,"
                         " targets, metrics, start_t_s, end_t_s, created_utc)"
                         " VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12) RETURNING ", kTrialCols}),
                    "insert_trial");
  u->bind(1, t.session_id).bind(2, t.subject_id).bind(3, t.method).bind(4, t.task).bind(5, t.index)
      .bind(6, t.attempt).bind(7, t.status).bind(8, t.targets.is_null() ? nlohmann::json::array() : t.targets)
      .bind(9, t.metrics).bind(10, t.start_t_s).bind(11, t.end_t_s).bind(12, utc_now());
  u->step();
  Trial out = read_trial(*u);
  u->run();
  tx.commit();
  return out;
}

void Store::finish_trial(std::int64_t id, const std::string& status, const nlohmann::json& metrics, double end_t_s) {
  require_one_of("status", status, {"hit", "failed", "aborted"});
  std::lock_guard lk(impl_->mu);
  Impl::Tx tx(*impl_, "finish_trial");
  impl_->q("UPDATE trials SET status = ?2, metrics = ?3, end_t_s = ?4 WHERE id = ?1", "finish_trial")
      ->bind(1, id).bind(2, status).bind(3, metrics).bind(4, end_t_s).run();
  if (impl_->changes() == 0) throw DbError("not_found", "finish_trial: no trial " + std::to_string(id));
  tx.commit();
}

std::optional<Trial> Store::trial(std::int64_t id) {
  std::lock_guard lk(impl_->mu);
  return impl_->one<Trial>(cat({"SELECT ", kTrialCols, " FROM trials WHERE id = ?1"}), "trial", id, read_trial);
}

Page<Trial> Store::trials(const TrialFilter& f, const PageRequest& page) {
  check_page(page);
  // Only the given filters appear in the SQL, so each combination gets an index-friendly plan
  // (and its own cached statement).
  std::string sql = cat({"SELECT ", kTrialCols, " FROM trials WHERE id > ?1"});
  if (f.subject_id) sql += " AND subject_id = ?2";
  if (f.session_id) sql += " AND session_id = ?3";
  if (f.method) sql += " AND method = ?4";
  if (f.task) sql += " AND task = ?5";
  if (f.status) sql += " AND status = ?6";
  sql += " ORDER BY id LIMIT ?7";
  std::lock_guard lk(impl_->mu);
  auto u = impl_->q(sql, "trials");
  u->bind(1, page.after_id);
  if (f.subject_id) u->bind(2, *f.subject_id);
  if (f.session_id) u->bind(3, *f.session_id);
  if (f.method) u->bind(4, *f.method);
  if (f.task) u->bind(5, *f.task);
  if (f.status) u->bind(6, *f.status);
  return impl_->page<Trial>(std::move(u), page, 7, read_trial, &Trial::id);
}

std::vector<Step> Store::steps(std::int64_t trial_id) {
  std::lock_guard lk(impl_->mu);
  auto u = impl_->q(cat({"SELECT ", step_cols(), " FROM steps WHERE trial_id = ?1 ORDER BY k"}), "steps");
  u->bind(1, trial_id);
  std::vector<Step> out;
  while (u->step()) out.push_back(read_step(*u));
  return out;
}

void Store::insert_steps(const std::vector<Step>& steps) {
  if (steps.empty()) return;
  std::lock_guard lk(impl_->mu);
  Impl::Tx tx(*impl_, "insert_steps");
  for (const auto& s : steps) impl_->insert_step(s);
  tx.commit();
}

// --- frame reports and events -----------------------------------------------------------------
void Store::insert_frame_report(const FrameReport& f) {
  std::lock_guard lk(impl_->mu);
  Impl::Tx tx(*impl_, "insert_frame_report");
  impl_->q("INSERT INTO frame_reports (session_id, refresh_hz, frames, dropped, intervals_ms, created_utc)"
           " VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
           "insert_frame_report")
      ->bind(1, f.session_id).bind(2, f.refresh_hz).bind(3, f.frames).bind(4, f.dropped)
      .bind(5, f.intervals_ms.is_null() ? nlohmann::json::object() : f.intervals_ms).bind(6, utc_now()).run();
  tx.commit();
}

std::vector<FrameReport> Store::frame_reports(std::int64_t session_id) {
  std::lock_guard lk(impl_->mu);
  auto u = impl_->q(cat({"SELECT ", kFrameCols, " FROM frame_reports WHERE session_id = ?1 ORDER BY id"}),
                    "frame_reports");
  u->bind(1, session_id);
  std::vector<FrameReport> out;
  while (u->step()) out.push_back(read_frame(*u));
  return out;
}

Event Store::insert_event(const Event& e) {
  std::lock_guard lk(impl_->mu);
  Impl::Tx tx(*impl_, "insert_event");
  Event out = impl_->insert_event(e, "insert_event");
  tx.commit();
  return out;
}

void Store::insert_events(const std::vector<Event>& events) {
  if (events.empty()) return;
  std::lock_guard lk(impl_->mu);
  Impl::Tx tx(*impl_, "insert_events");
  for (const auto& e : events) impl_->insert_event(e, "insert_events");
  tx.commit();
}

Page<Event> Store::events(std::optional<std::int64_t> session_id, const PageRequest& page) {
  check_page(page);
  std::lock_guard lk(impl_->mu);
  auto u = impl_->q(cat({"SELECT ", kEventCols, " FROM events WHERE ",
                         session_id ? "session_id = ?1 AND " : "", "id > ?2 ORDER BY id LIMIT ?3"}),
                    "events");
  if (session_id) u->bind(1, *session_id);
  u->bind(2, page.after_id);
  return impl_->page<Event>(std::move(u), page, 3, read_event, &Event::id);
}

}  // namespace reach::db
