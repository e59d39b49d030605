#pragma once
// The product's store, on one of two engines chosen by the target given to open():
//   * a file path: SQLite, the embedded default (WAL, foreign keys on);
//   * a libpq URI, postgresql://USER[:PASSWORD]@HOST[:PORT]/DB?... or postgres://..., with
//     ?host=/socket/dir for a Unix socket: PostgreSQL.
// Numbered migrations (db/migrations/<sqlite|postgresql>, the same numbers in both) are applied
// at open, each in its own transaction, under a lock; prepared statements only. Knows nothing
// of HTTP. Thread-safe: every public method may be called from any thread (one connection
// behind a mutex). Steps and events from the session loops go through StepWriter (writer.hpp),
// which batches them in transactions.
//
// Ids are assigned by the database (> 0). Times are ISO-8601 UTC strings
// ("2026-12-13T21:00:00.123Z"). JSON columns are handed out as nlohmann::json.
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "reach/core/errors.hpp"
#include "reach/core/step.hpp"

namespace reach::db {

// Codes: db.open_failed (cannot open or create the file, or reach the server), db.migration_failed
// (a migration's SQL failed or the database is newer than this program), db.unwritable (disk
// full, read-only file or store, the PostgreSQL server's connection lost or out of resources),
// db.busy (another connection held a lock past busy_timeout_ms), db.constraint (a foreign key,
// unique or check constraint: the message names it the same way on both engines), db.not_found,
// db.schema_mismatch (open_read_only), db.sql (anything else). PostgreSQL's SQLSTATEs map to them:
// class 23 constraint; 40001, 40P01, 55P03 busy; 08, 53, 57P01..03, 25006 unwritable.
class DbError : public Error {
public:
  DbError(const std::string& reason, const std::string& message) : Error("db." + reason, message) {}
};

std::string utc_now();  // ISO-8601 with milliseconds, "Z"

// The target as it may be logged: a PostgreSQL URI without its password (user:***@host, and
// a password= parameter as ***); a file path unchanged.
std::string redacted_target(const std::string& target);
// True for a PostgreSQL URI (postgresql:// or postgres://); anything else is a SQLite file path.
bool is_postgresql_target(std::string_view target);

// A page of a list: items after the cursor, and the cursor of the next page (nullopt: last).
template <class T>
struct Page {
  std::vector<T> items;
  std::optional<std::int64_t> next;  // pass as `after_id` to get the next page
};

struct PageRequest {
  std::int64_t after_id = 0;  // return items with id > after_id, ascending id
  int limit = 50;             // 1..500
};

// ---------------------------------------------------------------------------------------------
struct Subject {
  std::int64_t id = 0;
  std::string code;   // unique, e.g. "S01"
  std::string notes;
  std::string created_utc, updated_utc;
};

struct Token {
  std::int64_t id = 0;
  std::string role;   // "admin" | "operator" | "supervisor"
  std::string label;
  std::string salt_hex;  // random per token
  std::string hash_hex;  // SHA-256(salt || secret), hex
  std::string created_utc;
  std::optional<std::string> revoked_utc;
};

struct Recording {
  std::int64_t id = 0;
  std::int64_t subject_id = 0;
  std::string origin;     // "calibration" | "session" (recorded by the server) | "upload"
  std::string format;     // "reach-f32" | "gdf" | "edf" | "bdf" | "mat"
  std::string path;       // relative to the var directory
  std::int64_t bytes = 0;
  std::string sha256_hex;
  double srate_hz = 0.0;
  int n_channels = 0;
  std::int64_t n_samples = 0;
  nlohmann::json meta = nlohmann::json::object();  // file name, channel names, ...
  std::string created_utc;
  std::optional<std::string> owner;  // the id of the server whose var directory holds the files
};

struct Calibration {
  std::int64_t id = 0;
  std::int64_t subject_id = 0;
  std::string status = "running";  // "running" | "done" | "failed"
  nlohmann::json request = nlohmann::json::object();   // the POST body as accepted
  nlohmann::json progress = nlohmann::json::object();  // {block, trial, n_blocks, ..., fraction}
  nlohmann::json report;                               // null until done (calib report JSON)
  std::optional<std::int64_t> model_id;
  std::optional<std::int64_t> recording_id;
  nlohmann::json error;                                // null or {"code", "message"}
  std::string created_utc;
  std::optional<std::string> finished_utc;
  std::optional<std::string> owner;                    // the id of the server that runs (ran) it
};

struct Model {
  std::int64_t id = 0;
  std::int64_t subject_id = 0;
  int version = 0;        // 1, 2, ... per subject, assigned by insert_model
  bool active = false;    // at most one active model per subject
  std::optional<std::int64_t> calibration_id;
  nlohmann::json model;   // calib::model_to_json
  std::string created_utc;
};

struct Session {
  std::int64_t id = 0;
  std::int64_t subject_id = 0;
  std::optional<std::int64_t> model_id;
  // "created" | "running" | "paused" | "stopped" (by a person) | "finished" (all trials done)
  // | "aborted" (server stopped or crashed while it ran) | "failed" (an error ended it)
  std::string state = "created";
  nlohmann::json config = nlohmann::json::object();  // the POST body as accepted, defaults filled
  nlohmann::json error;                              // null or {"code", "message"}
  std::string created_utc;
  std::optional<std::string> started_utc, ended_utc;
  std::optional<std::int64_t> recording_id;        // its EEG as it ran (origin "session")
  std::optional<std::string> owner;                // the id of the server that runs (ran) it
};

struct Trial {
  std::int64_t id = 0;
  std::int64_t session_id = 0;
  std::int64_t subject_id = 0;
  std::string method;  // "proposed" | "dav" | "dv"
  std::string task;    // "single" | "multi"
  int index = 0;       // 0-based target (single) or trial (multi) index within the session
  int attempt = 0;     // 0 = first try; a failed single-target trial is repeated with attempt+1
  std::string status = "running";  // "running" | "hit" | "failed" | "aborted"
  nlohmann::json targets = nlohmann::json::array();  // [[x, y], ...] px
  nlohmann::json metrics;                            // null until ended (task metrics JSON)
  double start_t_s = 0.0;                            // session time
  std::optional<double> end_t_s;
  std::string created_utc;
};

// One 0.5 s decision step of a trial: the units of the columns are in the names.
// A step as the store keeps it: the step and the trial it belongs to (trial_index and attempt
// come from the trial when read).
struct Step : core::Step {
  std::int64_t trial_id = 0;
};

struct FrameReport {
  std::int64_t session_id = 0;
  double refresh_hz = 0.0;
  std::int64_t frames = 0, dropped = 0;
  nlohmann::json intervals_ms = nlohmann::json::object();  // {mean, sd, p99, max}
  std::string created_utc;
};

struct Event {
  std::int64_t id = 0;
  std::optional<std::int64_t> session_id;
  std::string level = "info";  // "info" | "warning" | "error"
  std::string kind;            // e.g. "eeg.stalled", "arm.stopped", "server.started"
  std::string message;
  nlohmann::json data = nlohmann::json::object();
  std::string created_utc;
};

// The paper's study run by the server; its sessions carry config.experiment_id.
struct Experiment {
  std::int64_t id = 0;
  std::string status = "running";  // "running" | "done" | "failed"
  nlohmann::json request = nlohmann::json::object();
  nlohmann::json progress = nlohmann::json::object();  // {sessions_done, sessions_total, fraction}
  nlohmann::json summary;                              // null until done (the --json summary)
  nlohmann::json error;                                // null or {"code", "message"}
  std::string created_utc;
  std::optional<std::string> finished_utc;
  std::optional<std::string> owner;                    // the id of the server that runs (ran) it
};

// A server that shares the database: its row lives while it heartbeats.
struct Server {
  std::string id;          // StoreOptions::server_id
  std::string public_url;  // where browsers and clients reach it ("" if it did not say)
  std::string started_utc, heartbeat_utc;
};

struct TrialFilter {
  std::optional<std::int64_t> subject_id, session_id;
  std::optional<std::string> method, task, status;
};

// What a crashed server left running, ended: at its own restart (open) or by another server
// once its heartbeat is too old (recover_silent_servers).
struct Recovery {
  int trials_aborted = 0;        // left "running", now "aborted" (steps kept)
  int sessions_aborted = 0;      // left "running"/"paused"/"created"-and-started, now "aborted"
  int calibrations_failed = 0;   // left "running", now "failed"
  int experiments_failed = 0;    // the same for experiments
};

// What open() found and did; the recovery's error code is server.restarted.
struct OpenReport : Recovery {
  int schema_version_before = 0;
  int schema_version = 0;
};

// A silent server another one declared dead, and what of its work that ended (error code
// server.lost).
struct SilentServer {
  Server server;
  Recovery recovered;
};

// Knobs of open(). The defaults are what the service uses.
struct StoreOptions {
  // How long a write waits for another connection's lock (SQLite's busy timeout, PostgreSQL's
  // lock_timeout); also PostgreSQL's connect timeout, rounded up to whole seconds (at least 2).
  int busy_timeout_ms = 2000;
  // Empty: the migrations compiled into the library for the target's engine. Else the *.sql
  // files of this directory (written for that engine).
  std::filesystem::path migrations_dir;
  // The server this store serves, when several share the database: the sessions, calibrations
  // and experiments it inserts name it as their owner, and open() ends only what this server
  // left running (and what no live server owns). Empty: one server owns the database, and
  // open() ends everything left running.
  std::string server_id;
};

class Store {
public:
  // Opens `target`: a file path (SQLite: the file and its parent directory are created if
  // needed; WAL, foreign keys, a busy timeout) or a postgresql:// / postgres:// URI (the
  // database must exist; the server is reached through libpq). Then applies the pending
  // migrations in one transaction each under a lock, so two processes opening one database at
  // once apply each once (SQLite: BEGIN IMMEDIATE; PostgreSQL: an advisory lock), the version
  // table being schema_version; then recovers what a crash left running. The migrations are
  // compiled into the library (the binary works from any directory) unless
  // options.migrations_dir names others. An unreachable server is db.open_failed naming the
  // URI without its password.
  static std::unique_ptr<Store> open(const std::filesystem::path& target);
  static std::unique_ptr<Store> open(const std::filesystem::path& target, const StoreOptions& options);
  // Opens an existing database to read it only (reports, `reach experiment --from-db`): no
  // migration and no crash recovery (a running server may own it), every write refused
  // (db.unwritable). Throws DbError("open_failed") when the file or database does not exist
  // and DbError("schema_mismatch") when its schema version is not the newest migration's.
  static std::unique_ptr<Store> open_read_only(const std::filesystem::path& target, const StoreOptions& options = {});
  static int newest_migration();  // the schema version this program brings its files to
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  const OpenReport& open_report() const;
  int schema_version() const;
  // "ok" or SQLite's report; on PostgreSQL, which checks every constraint as it writes, "ok"
  // when the server answers.
  std::string integrity_check();
  // While on, every write fails with db.unwritable (SQLite's query_only, PostgreSQL's
  // default_transaction_read_only), e.g. while a backup copies the file; reads go on.
  void set_read_only(bool on);

  // Subjects. insert throws DbError("constraint") when the code exists.
  Subject insert_subject(const std::string& code, const std::string& notes);
  std::optional<Subject> subject(std::int64_t id);
  Page<Subject> subjects(const PageRequest& page);
  // Changes the given fields; nullopt when the id is unknown.
  std::optional<Subject> update_subject(std::int64_t id, const std::optional<std::string>& code,
                                        const std::optional<std::string>& notes);
  // Deletes the subject and everything that belongs to it (recordings' rows, calibrations,
  // models, sessions, trials, steps). false when the id is unknown.
  bool delete_subject(std::int64_t id);

  // Tokens.
  Token insert_token(const std::string& role, const std::string& label, const std::string& salt_hex,
                     const std::string& hash_hex);
  std::vector<Token> active_tokens();  // not revoked
  Page<Token> tokens(const PageRequest& page);
  bool revoke_token(std::int64_t id);  // false when unknown or already revoked

  // Recordings.
  Recording insert_recording(const Recording& r);  // id and created_utc assigned
  std::optional<Recording> recording(std::int64_t id);
  // What a recording written as it ran ends with: bytes, sha256_hex, n_samples and meta.
  void finish_recording(const Recording& r);
  // Removes the row; the calibrations and sessions that pointed at it keep a null link. The
  // files are the caller's. False when there is no such recording.
  bool delete_recording(std::int64_t id);
  std::int64_t recordings_bytes();  // the bytes of every recording the store knows
  std::vector<Recording> unfinished_recordings();  // meta.status "recording": written as a run went
  void set_session_recording(std::int64_t session_id, std::int64_t recording_id);
  Page<Recording> recordings(std::int64_t subject_id, const PageRequest& page);

  // Calibrations.
  Calibration insert_calibration(std::int64_t subject_id, const nlohmann::json& request);
  std::optional<Calibration> calibration(std::int64_t id);
  Page<Calibration> calibrations(std::int64_t subject_id, const PageRequest& page);
  void update_calibration_progress(std::int64_t id, const nlohmann::json& progress);
  // status "done" (report, model_id, recording_id set) or "failed" (error set); finished_utc now.
  void finish_calibration(std::int64_t id, const std::string& status, const nlohmann::json& report,
                          std::optional<std::int64_t> model_id, std::optional<std::int64_t> recording_id,
                          const nlohmann::json& error);

  // Models. insert_model assigns the next version of the subject; activate=true makes it the
  // subject's active model (and deactivates the others) in the same transaction.
  Model insert_model(std::int64_t subject_id, std::optional<std::int64_t> calibration_id,
                     const nlohmann::json& model, bool activate);
  std::optional<Model> model(std::int64_t id);
  std::vector<Model> models(std::int64_t subject_id);  // by version
  std::optional<Model> active_model(std::int64_t subject_id);
  bool activate_model(std::int64_t subject_id, std::int64_t model_id);  // false: not that subject's

  // Sessions.
  Session insert_session(std::int64_t subject_id, std::optional<std::int64_t> model_id,
                         const nlohmann::json& config);
  std::optional<Session> session(std::int64_t id);
  Page<Session> sessions(std::optional<std::int64_t> subject_id, const PageRequest& page);
  // Sets the state (and started_utc on the first "running", ended_utc on a final state).
  void set_session_state(std::int64_t id, const std::string& state, const nlohmann::json& error = nullptr);
  bool subject_has_live_session(std::int64_t subject_id);  // created, running or paused

  // Trials and steps. Steps normally arrive through StepWriter; insert_steps is its batch call.
  Trial insert_trial(const Trial& t);  // id and created_utc assigned
  void finish_trial(std::int64_t id, const std::string& status, const nlohmann::json& metrics, double end_t_s);
  std::optional<Trial> trial(std::int64_t id);
  Page<Trial> trials(const TrialFilter& filter, const PageRequest& page);
  std::vector<Step> steps(std::int64_t trial_id);  // by k
  void insert_steps(const std::vector<Step>& steps);  // one transaction

  // Frame reports and events.
  void insert_frame_report(const FrameReport& f);
  std::vector<FrameReport> frame_reports(std::int64_t session_id);
  Event insert_event(const Event& e);
  void insert_events(const std::vector<Event>& events);  // one transaction
  Page<Event> events(std::optional<std::int64_t> session_id, const PageRequest& page);

  // Experiments.
  Experiment insert_experiment(const nlohmann::json& request);
  std::optional<Experiment> experiment(std::int64_t id);
  Page<Experiment> experiments(const PageRequest& page);
  void update_experiment_progress(std::int64_t id, const nlohmann::json& progress);
  void finish_experiment(std::int64_t id, const std::string& status, const nlohmann::json& summary,
                         const nlohmann::json& error);

  // Several servers. register_server writes this server's row (StoreOptions::server_id; a
  // restart replaces it), heartbeat() its time: false when the row is gone, i.e. another
  // server declared this one dead and ended its work. unregister_server at a clean stop.
  // DbError("sql") without a server id.
  void register_server(const std::string& public_url);
  bool heartbeat();
  void unregister_server();
  std::vector<Server> servers();  // by id
  std::optional<Server> server(const std::string& id);
  // Every other server whose heartbeat is older than `silent`: its row deleted and its running
  // trials aborted, its live sessions aborted, its running calibrations and experiments failed,
  // all in one transaction per server. The transaction that deletes the row is the only one
  // that goes on, so of several servers sweeping at once exactly one recovers a dead one.
  // Heartbeats are compared by their UTC text, so the servers' clocks must agree (NTP) to well
  // within `silent`.
  std::vector<SilentServer> recover_silent_servers(std::chrono::milliseconds silent);

  // Tokens: inserts an admin token only if there is no active one, under the lock the
  // migrations take, so that of several servers starting at once one bootstraps it.
  std::optional<Token> insert_admin_token_if_none(const std::string& label, const std::string& salt_hex,
                                                  const std::string& hash_hex);

  // Seconds spent in the last write transactions, for /metrics (each write call records one).
  std::vector<double> take_write_latencies_s();

private:
  Store();
  struct Impl;  // db/src/store_impl.hpp
  std::unique_ptr<Impl> impl_;
};

}  // namespace reach::db
