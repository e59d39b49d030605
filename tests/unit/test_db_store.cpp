// The SQLite store on real files under /tmp: migrations, every repository call, pagination,
// cascades, constraints, and the recovery of what a killed process left running.
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>

#include "reach/db/store.hpp"
#include "sqlite.hpp"  // db/src: the private result-code mapping

namespace fs = std::filesystem;
using namespace reach::db;
using nlohmann::json;

namespace {

// A fresh directory under /tmp, removed with everything in it.
struct TempDir {
  fs::path path;
  TempDir() {
    char tmpl[] = "/tmp/reach_db_test_XXXXXX";
    path = mkdtemp(tmpl);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

// Runs SQL on the file through a connection of its own (not the store's).
void raw_exec(const fs::path& file, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(file.c_str(), &db), SQLITE_OK);
  char* err = nullptr;
  const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err);
  const std::string msg = err ? err : "";
  sqlite3_free(err);
  sqlite3_close(db);
  ASSERT_EQ(rc, SQLITE_OK) << msg;
}

// The result code of SQL run on a connection of its own.
int raw_rc(const fs::path& file, const std::string& sql) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open(file.c_str(), &db), SQLITE_OK);
  const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr);
  sqlite3_close(db);
  return rc;
}

std::int64_t raw_count(const fs::path& file, const std::string& sql) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open(file.c_str(), &db), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
  std::int64_t n = -1;
  if (sqlite3_step(st) == SQLITE_ROW) n = sqlite3_column_int64(st, 0);
  sqlite3_finalize(st);
  sqlite3_close(db);
  return n;
}

template <class F> std::string error_code_of(F&& f) {
  try {
    f();
  } catch (const reach::Error& e) {
    return e.code();
  }
  return "no error";
}

class StoreTest : public ::testing::Test {
protected:
  TempDir dir;
  fs::path file = dir.path / "var" / "reach.db";
  std::unique_ptr<Store> store = Store::open(file);

  Trial make_trial(std::int64_t session_id, std::int64_t subject_id, const std::string& method = "proposed",
                   const std::string& task = "single", int index = 0) {
    Trial t;
    t.session_id = session_id;
    t.subject_id = subject_id;
    t.method = method;
    t.task = task;
    t.index = index;
    t.targets = json::array({json::array({100.0, 200.0})});
    t.start_t_s = 10.0;
    return t;
  }
  static Step make_step(std::int64_t trial_id, int k) {
    Step s;
    s.trial_id = trial_id;
    s.k = k;
    s.t_s = 0.5 * (k + 1);
    s.cls = k % 4;
    s.rho = {0.1, 0.2, 0.3, 0.4 + k};
    s.alpha = 1.5;
    s.d = -0.25;
    s.speed_px_s = 27.0;
    s.vx_px_s = 3.0;
    s.vy_px_s = -4.0;
    s.cursor_x_px = 10.0 + k;
    s.cursor_y_px = 20.0;
    s.target_x_px = 300.0;
    s.target_y_px = 400.0;
    s.tcp_x_mm = 1.0;
    s.tcp_y_mm = 2.0;
    s.tcp_z_mm = 3.0;
    s.projected_x_mm = 4.0;
    s.projected_y_mm = 5.0;
    s.tracking_error_mm = 0.75;
    s.gaze = (k + 3) % 8;
    s.gaze_changes = k % 3;
    return s;
  }
};

}  // namespace

// --- opening and migrations -------------------------------------------------------------------
TEST_F(StoreTest, Open_EmptyFile_AppliesEveryMigration) {
  EXPECT_TRUE(fs::exists(file));  // the parent directory was created too
  EXPECT_EQ(store->open_report().schema_version_before, 0);
  EXPECT_EQ(store->schema_version(), Store::newest_migration());
  EXPECT_GE(Store::newest_migration(), 1);
  EXPECT_EQ(raw_count(file, "SELECT MAX(version) FROM schema_version"), Store::newest_migration());
  for (const char* table : {"subjects", "tokens", "recordings", "calibrations", "models", "sessions", "trials",
                            "steps", "frame_reports", "events", "experiments"})
    EXPECT_EQ(raw_count(file, std::string("SELECT COUNT(*) FROM sqlite_master WHERE type = 'table' AND name = '") +
                                  table + "'"),
              1)
        << table;
  EXPECT_EQ(store->integrity_check(), "ok");
}

TEST_F(StoreTest, Open_SetsWalAndForeignKeys) {
  EXPECT_TRUE(fs::exists(file.string() + "-wal"));
  // journal_mode is persistent in the file: a fresh connection sees it.
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(file.c_str(), &db), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(db, "PRAGMA journal_mode", -1, &st, nullptr);
  ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
  EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)), "wal");
  sqlite3_finalize(st);
  sqlite3_close(db);
  // Foreign keys are enforced on the store's connection.
  EXPECT_EQ(error_code_of([&] { store->insert_session(12345, std::nullopt, json::object()); }), "db.constraint");
}

TEST_F(StoreTest, Open_Twice_IsIdempotent) {
  const auto s = store->insert_subject("S01", "first");
  store.reset();
  store = Store::open(file);
  EXPECT_EQ(store->open_report().schema_version_before, Store::newest_migration());
  EXPECT_EQ(store->schema_version(), Store::newest_migration());
  EXPECT_EQ(raw_count(file, "SELECT COUNT(*) FROM schema_version"), Store::newest_migration());
  ASSERT_TRUE(store->subject(s.id));
  EXPECT_EQ(store->subject(s.id)->code, "S01");
  EXPECT_EQ(store->open_report().trials_aborted + store->open_report().sessions_aborted +
                store->open_report().calibrations_failed,
            0);
}

TEST_F(StoreTest, Open_NewerSchemaThanProgram_IsRefusedNamingBothVersions) {
  store.reset();
  raw_exec(file, "INSERT INTO schema_version (version, name, applied_utc) VALUES (99, '0099_future.sql', 'x')");
  try {
    Store::open(file);
    FAIL() << "a newer file was opened";
  } catch (const DbError& e) {
    EXPECT_EQ(e.code(), "db.migration_failed");
    const std::string msg = e.what();
    EXPECT_NE(msg.find("99"), std::string::npos) << msg;
    EXPECT_NE(msg.find("migration " + std::to_string(Store::newest_migration())), std::string::npos) << msg;
  }
}

TEST_F(StoreTest, Migration4_KeepsEveryRecordingAndTheCalibrationsLinksToThem) {
  // A store at schema version 3 (before session recordings), with a calibration's recording.
  TempDir mig;
  for (const auto& m : fs::directory_iterator(fs::path(REACH_SOURCE_DIR) / "db/migrations"))
    if (m.path().filename().string() < "0004") fs::copy_file(m.path(), mig.path / m.path().filename());
  const fs::path f = dir.path / "v3.db";
  std::int64_t cal_id = 0, rec_id = 0;
  {
    StoreOptions o;
    o.migrations_dir = mig.path;
    auto old = Store::open(f, o);
    ASSERT_EQ(old->schema_version(), 3);
    const auto subj = old->insert_subject("V3", "");
    Recording r;
    r.subject_id = subj.id;
    r.origin = "calibration";
    r.format = "reach-f32";
    r.path = "recordings/calibration-1.json";
    r.bytes = 1234;
    r.sha256_hex = std::string(64, 'a');
    r.srate_hz = 512;
    r.n_channels = 9;
    r.n_samples = 100;
    rec_id = old->insert_recording(r).id;
    cal_id = old->insert_calibration(subj.id, json::object()).id;
    old->finish_calibration(cal_id, "done", json::object(), std::nullopt, rec_id, nullptr);
  }
  auto now = Store::open(f);
  EXPECT_EQ(now->schema_version(), Store::newest_migration());
  ASSERT_TRUE(now->recording(rec_id));
  EXPECT_EQ(now->recording(rec_id)->bytes, 1234);
  EXPECT_EQ(now->calibration(cal_id)->recording_id, rec_id);
  // Sessions now link their own recordings.
  const auto sess = now->insert_session(now->calibration(cal_id)->subject_id, std::nullopt, json::object());
  Recording sr = *now->recording(rec_id);
  sr.origin = "session";
  const auto srec = now->insert_recording(sr);
  now->set_session_recording(sess.id, srec.id);
  EXPECT_EQ(now->session(sess.id)->recording_id, srec.id);
  EXPECT_TRUE(now->delete_recording(srec.id));
  EXPECT_FALSE(now->delete_recording(srec.id));
  EXPECT_EQ(now->session(sess.id)->recording_id, std::nullopt);  // the link is cleared, the session kept
  EXPECT_EQ(now->recordings_bytes(), 1234);
}

TEST_F(StoreTest, Open_FailingMigration_RollsBackOnlyThatMigration) {
  TempDir mig;
  // The real migrations, then two of the test's own.
  for (const auto& m : fs::directory_iterator(fs::path(REACH_SOURCE_DIR) / "db/migrations"))
    fs::copy_file(m.path(), mig.path / m.path().filename());
  const int n = Store::newest_migration();
  auto name = [&](int v, const char* what) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%04d_%s.sql", v, what);
    return mig.path / buf;
  };
  std::ofstream(name(n + 1, "a")) << "CREATE TABLE a (x INTEGER);\n";
  std::ofstream(name(n + 2, "b")) << "CREATE TABLE b (x INTEGER);\nSELEC nonsense;\n";
  const fs::path f2 = dir.path / "custom.db";
  StoreOptions o;
  o.migrations_dir = mig.path;
  try {
    Store::open(f2, o);
    FAIL() << "the bad migration was accepted";
  } catch (const DbError& e) {
    EXPECT_EQ(e.code(), "db.migration_failed");
    EXPECT_NE(std::string(e.what()).find(name(n + 2, "b").filename().string()), std::string::npos) << e.what();
  }
  EXPECT_EQ(raw_count(f2, "SELECT MAX(version) FROM schema_version"), n + 1);
  EXPECT_EQ(raw_count(f2, "SELECT COUNT(*) FROM sqlite_master WHERE name = 'a'"), 1);
  EXPECT_EQ(raw_count(f2, "SELECT COUNT(*) FROM sqlite_master WHERE name = 'b'"), 0);
  // Fixed, it applies on the next open.
  std::ofstream(name(n + 2, "b"), std::ios::trunc) << "CREATE TABLE b (x INTEGER);\n";
  auto s = Store::open(f2, o);
  EXPECT_EQ(s->open_report().schema_version_before, n + 1);
  EXPECT_EQ(s->schema_version(), n + 2);
  EXPECT_EQ(raw_count(f2, "SELECT COUNT(*) FROM sqlite_master WHERE name = 'b'"), 1);
}

TEST_F(StoreTest, Open_NotADatabase_IsOpenFailed) {
  const fs::path junk = dir.path / "junk.db";
  std::ofstream(junk) << std::string(8192, 'x');
  EXPECT_EQ(error_code_of([&] { Store::open(junk); }), "db.open_failed");
}

TEST(StoreUtc, UtcNow_IsIso8601WithMillisecondsAndZ) {
  EXPECT_TRUE(std::regex_match(utc_now(), std::regex(R"(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}Z)"))) << utc_now();
}

// --- subjects ---------------------------------------------------------------------------------
TEST_F(StoreTest, Subject_InsertGetUpdate_RoundTrips) {
  const auto s = store->insert_subject("S01", "pilot");
  EXPECT_GT(s.id, 0);
  EXPECT_EQ(s.code, "S01");
  EXPECT_EQ(s.notes, "pilot");
  EXPECT_EQ(s.created_utc, s.updated_utc);
  const auto got = store->subject(s.id);
  ASSERT_TRUE(got);
  EXPECT_EQ(got->code, "S01");
  EXPECT_FALSE(store->subject(s.id + 100));

  const auto u1 = store->update_subject(s.id, std::nullopt, std::string("notes only"));
  ASSERT_TRUE(u1);
  EXPECT_EQ(u1->code, "S01");
  EXPECT_EQ(u1->notes, "notes only");
  const auto u2 = store->update_subject(s.id, std::string("S01b"), std::nullopt);
  ASSERT_TRUE(u2);
  EXPECT_EQ(u2->code, "S01b");
  EXPECT_EQ(u2->notes, "notes only");
  EXPECT_FALSE(store->update_subject(999, std::string("X"), std::nullopt));
}

TEST_F(StoreTest, Subject_DuplicateCode_IsConstraintNamingTheColumn) {
  store->insert_subject("S01", "");
  try {
    store->insert_subject("S01", "again");
    FAIL();
  } catch (const DbError& e) {
    EXPECT_EQ(e.code(), "db.constraint");
    EXPECT_EQ(std::string(e.what()), "insert_subject: UNIQUE constraint failed: subjects.code");
  }
  const auto other = store->insert_subject("S02", "");
  EXPECT_EQ(error_code_of([&] { store->update_subject(other.id, std::string("S01"), std::nullopt); }),
            "db.constraint");
  // The failed statements left no transaction open: writes go on.
  EXPECT_NO_THROW(store->insert_subject("S03", ""));
}

TEST_F(StoreTest, Subject_EmptyCode_IsInvalidArgument) {
  EXPECT_THROW(store->insert_subject("", ""), reach::InvalidArgument);
}

TEST_F(StoreTest, DeleteSubject_RemovesEverythingThatBelongsToIt) {
  const auto a = store->insert_subject("A", "");
  const auto b = store->insert_subject("B", "");
  for (const auto& s : {a, b}) {
    Recording r;
    r.subject_id = s.id;
    r.origin = "calibration";
    r.format = "reach-f32";
    r.path = "rec/x.f32";
    const auto rec = store->insert_recording(r);
    const auto cal = store->insert_calibration(s.id, json::object());
    const auto m = store->insert_model(s.id, cal.id, json{{"w", 1}}, true);
    store->finish_calibration(cal.id, "done", json{{"ok", true}}, m.id, rec.id, nullptr);
    const auto ses = store->insert_session(s.id, m.id, json::object());
    const auto t = store->insert_trial(make_trial(ses.id, s.id));
    store->insert_steps({make_step(t.id, 0), make_step(t.id, 1)});
    store->insert_frame_report({ses.id, 60.0, 100, 1, json{{"mean", 16.7}}, ""});
    store->insert_event({0, ses.id, "info", "arm.stopped", "", json::object(), ""});
  }
  EXPECT_TRUE(store->delete_subject(a.id));
  EXPECT_FALSE(store->delete_subject(a.id));
  EXPECT_FALSE(store->subject(a.id));
  for (const char* table : {"recordings", "calibrations", "models", "sessions", "trials", "frame_reports"})
    EXPECT_EQ(raw_count(file, std::string("SELECT COUNT(*) FROM ") + table), 1) << table << " keeps only B's row";
  EXPECT_EQ(raw_count(file, "SELECT COUNT(*) FROM steps"), 2);
  EXPECT_EQ(raw_count(file, "SELECT COUNT(*) FROM events"), 1);
  EXPECT_EQ(raw_count(file, "SELECT COUNT(*) FROM trials WHERE subject_id = " + std::to_string(a.id)), 0);
  EXPECT_EQ(store->trials({}, {}).items.size(), 1u);
  EXPECT_EQ(store->integrity_check(), "ok");
  EXPECT_EQ(raw_count(file, "SELECT COUNT(*) FROM pragma_foreign_key_check"), 0);
}

// --- tokens -----------------------------------------------------------------------------------
TEST_F(StoreTest, Token_InsertListRevoke) {
  const auto t1 = store->insert_token("admin", "bootstrap", "aa", "h1");
  const auto t2 = store->insert_token("operator", "lab pc", "bb", "h2");
  EXPECT_EQ(t1.role, "admin");
  EXPECT_EQ(t2.salt_hex, "bb");
  EXPECT_FALSE(t1.revoked_utc);
  EXPECT_EQ(store->active_tokens().size(), 2u);
  EXPECT_TRUE(store->revoke_token(t1.id));
  EXPECT_FALSE(store->revoke_token(t1.id));  // already revoked
  EXPECT_FALSE(store->revoke_token(999));
  const auto active = store->active_tokens();
  ASSERT_EQ(active.size(), 1u);
  EXPECT_EQ(active[0].hash_hex, "h2");
  const auto all = store->tokens({});
  ASSERT_EQ(all.items.size(), 2u);
  EXPECT_TRUE(all.items[0].revoked_utc);
  EXPECT_FALSE(all.next);
  EXPECT_THROW(store->insert_token("root", "", "cc", "h3"), reach::InvalidArgument);
  EXPECT_EQ(error_code_of([&] { store->insert_token("admin", "", "dd", "h2"); }), "db.constraint");
}

// --- recordings -------------------------------------------------------------------------------
TEST_F(StoreTest, Recording_InsertGetList) {
  const auto s = store->insert_subject("S01", "");
  Recording r;
  r.subject_id = s.id;
  r.origin = "upload";
  r.format = "gdf";
  r.path = "uploads/a.gdf";
  r.bytes = 123456789012;
  r.sha256_hex = "ab12";
  r.srate_hz = 256.0;
  r.n_channels = 8;
  r.n_samples = 76800;
  r.meta = json{{"file_name", "a.gdf"}, {"channels", {"O1", "Oz"}}};
  const auto got = store->insert_recording(r);
  EXPECT_GT(got.id, 0);
  EXPECT_FALSE(got.created_utc.empty());
  const auto back = store->recording(got.id);
  ASSERT_TRUE(back);
  EXPECT_EQ(back->bytes, 123456789012);
  EXPECT_EQ(back->format, "gdf");
  EXPECT_DOUBLE_EQ(back->srate_hz, 256.0);
  EXPECT_EQ(back->n_channels, 8);
  EXPECT_EQ(back->n_samples, 76800);
  EXPECT_EQ(back->meta, r.meta);
  EXPECT_FALSE(store->recording(got.id + 1));
  EXPECT_EQ(store->recordings(s.id, {}).items.size(), 1u);
  EXPECT_TRUE(store->recordings(s.id + 1, {}).items.empty());
  r.subject_id = 999;
  EXPECT_EQ(error_code_of([&] { store->insert_recording(r); }), "db.constraint");
}

// --- calibrations -----------------------------------------------------------------------------
TEST_F(StoreTest, Calibration_RunsProgressesAndFinishes) {
  const auto s = store->insert_subject("S01", "");
  const json req = {{"blocks", 4}, {"source", "virtual"}};
  auto c = store->insert_calibration(s.id, req);
  EXPECT_EQ(c.status, "running");
  EXPECT_EQ(c.request, req);
  EXPECT_TRUE(c.report.is_null());
  EXPECT_TRUE(c.error.is_null());
  EXPECT_FALSE(c.finished_utc);
  store->update_calibration_progress(c.id, json{{"block", 2}, {"fraction", 0.5}});
  EXPECT_DOUBLE_EQ(store->calibration(c.id)->progress["fraction"].get<double>(), 0.5);

  const auto m = store->insert_model(s.id, c.id, json{{"kind", "cca"}}, true);
  store->finish_calibration(c.id, "done", json{{"accuracy", 0.9}}, m.id, std::nullopt, nullptr);
  c = *store->calibration(c.id);
  EXPECT_EQ(c.status, "done");
  EXPECT_EQ(c.model_id, m.id);
  EXPECT_FALSE(c.recording_id);
  EXPECT_DOUBLE_EQ(c.report["accuracy"].get<double>(), 0.9);
  EXPECT_TRUE(c.finished_utc);

  const auto c2 = store->insert_calibration(s.id, json::object());
  store->finish_calibration(c2.id, "failed", nullptr, std::nullopt, std::nullopt,
                            json{{"code", "eeg.stalled"}, {"message", "no samples"}});
  EXPECT_EQ(store->calibration(c2.id)->error["code"], "eeg.stalled");
  EXPECT_TRUE(store->calibration(c2.id)->report.is_null());
  EXPECT_EQ(store->calibrations(s.id, {}).items.size(), 2u);
  EXPECT_THROW(store->finish_calibration(c2.id, "running", nullptr, std::nullopt, std::nullopt, nullptr),
               reach::InvalidArgument);
  EXPECT_EQ(error_code_of([&] { store->update_calibration_progress(999, json::object()); }), "db.not_found");
  EXPECT_EQ(error_code_of([&] { store->insert_calibration(999, json::object()); }), "db.constraint");
}

TEST_F(StoreTest, Experiment_RunsProgressesFinishesAndRecovers) {
  auto e = store->insert_experiment(json{{"subjects", 2}, {"seed", 7}});
  EXPECT_EQ(e.status, "running");
  EXPECT_TRUE(e.summary.is_null());
  store->update_experiment_progress(e.id, json{{"subjects_done", 1}, {"subjects", 2}, {"fraction", 0.5}});
  EXPECT_DOUBLE_EQ(store->experiment(e.id)->progress["fraction"].get<double>(), 0.5);
  store->finish_experiment(e.id, "done", json{{"wall_s", 3.0}}, nullptr);
  e = *store->experiment(e.id);
  EXPECT_EQ(e.status, "done");
  EXPECT_TRUE(e.finished_utc);
  EXPECT_DOUBLE_EQ(e.summary["wall_s"].get<double>(), 3.0);
  EXPECT_THROW(store->finish_experiment(e.id, "running", nullptr, nullptr), reach::InvalidArgument);
  EXPECT_EQ(error_code_of([&] { store->update_experiment_progress(999, json::object()); }), "db.not_found");
  // One left running by a crash fails at the next open, with server.restarted.
  const auto left = store->insert_experiment(json::object());
  store.reset();
  store = Store::open(file);
  EXPECT_EQ(store->open_report().experiments_failed, 1);
  EXPECT_EQ(store->experiment(left.id)->status, "failed");
  EXPECT_EQ(store->experiment(left.id)->error["code"], "server.restarted");
  EXPECT_EQ(store->experiments({}).items.size(), 2u);
}

// --- models -----------------------------------------------------------------------------------
TEST_F(StoreTest, Model_VersionsCountPerSubjectAndOneIsActive) {
  const auto a = store->insert_subject("A", "");
  const auto b = store->insert_subject("B", "");
  const auto m1 = store->insert_model(a.id, std::nullopt, json{{"v", 1}}, true);
  const auto m2 = store->insert_model(a.id, std::nullopt, json{{"v", 2}}, false);
  const auto m3 = store->insert_model(a.id, std::nullopt, json{{"v", 3}}, true);
  const auto b1 = store->insert_model(b.id, std::nullopt, json{{"v", "b"}}, true);
  EXPECT_EQ(m1.version, 1);
  EXPECT_EQ(m2.version, 2);
  EXPECT_EQ(m3.version, 3);
  EXPECT_EQ(b1.version, 1);
  EXPECT_FALSE(m2.active);
  EXPECT_EQ(store->model(m2.id)->model, json({{"v", 2}}));

  const auto list = store->models(a.id);
  ASSERT_EQ(list.size(), 3u);
  EXPECT_EQ(list[0].version, 1);
  EXPECT_EQ(list[2].version, 3);
  EXPECT_FALSE(list[0].active);  // m3 took over
  EXPECT_TRUE(list[2].active);
  EXPECT_EQ(store->active_model(a.id)->id, m3.id);
  EXPECT_EQ(store->active_model(b.id)->id, b1.id);

  EXPECT_TRUE(store->activate_model(a.id, m1.id));
  EXPECT_EQ(store->active_model(a.id)->id, m1.id);
  EXPECT_FALSE(store->activate_model(a.id, b1.id));  // not A's
  EXPECT_FALSE(store->activate_model(a.id, 999));
  EXPECT_EQ(store->active_model(a.id)->id, m1.id);
  EXPECT_EQ(store->active_model(b.id)->id, b1.id);
  EXPECT_EQ(raw_count(file, "SELECT COUNT(*) FROM models WHERE active = 1"), 2);
  // The file itself refuses a second active model.
  store.reset();
  EXPECT_EQ(raw_rc(file, "UPDATE models SET active = 1 WHERE id = " + std::to_string(m2.id)), SQLITE_CONSTRAINT);
}

TEST_F(StoreTest, Model_NoneActive_WhenNoneWasActivated) {
  const auto a = store->insert_subject("A", "");
  EXPECT_FALSE(store->active_model(a.id));
  store->insert_model(a.id, std::nullopt, json::object(), false);
  EXPECT_FALSE(store->active_model(a.id));
  EXPECT_EQ(error_code_of([&] { store->insert_model(999, std::nullopt, json::object(), true); }), "db.constraint");
}

// --- sessions ---------------------------------------------------------------------------------
TEST_F(StoreTest, Session_StatesSetTheirTimes) {
  const auto s = store->insert_subject("S01", "");
  const json cfg = {{"method", "proposed"}, {"task", "single"}};
  auto x = store->insert_session(s.id, std::nullopt, cfg);
  EXPECT_EQ(x.state, "created");
  EXPECT_EQ(x.config, cfg);
  EXPECT_FALSE(x.started_utc);
  EXPECT_TRUE(store->subject_has_live_session(s.id));

  store->set_session_state(x.id, "running");
  x = *store->session(x.id);
  ASSERT_TRUE(x.started_utc);
  const std::string started = *x.started_utc;
  store->set_session_state(x.id, "paused");
  store->set_session_state(x.id, "running");
  x = *store->session(x.id);
  EXPECT_EQ(*x.started_utc, started);  // the first start stays
  EXPECT_FALSE(x.ended_utc);
  EXPECT_TRUE(store->subject_has_live_session(s.id));

  store->set_session_state(x.id, "failed", json{{"code", "arm.stopped"}, {"message", "protective stop"}});
  x = *store->session(x.id);
  EXPECT_EQ(x.state, "failed");
  EXPECT_TRUE(x.ended_utc);
  EXPECT_EQ(x.error["code"], "arm.stopped");
  EXPECT_FALSE(store->subject_has_live_session(s.id));

  EXPECT_THROW(store->set_session_state(x.id, "exploded"), reach::InvalidArgument);
  EXPECT_EQ(error_code_of([&] { store->set_session_state(999, "running"); }), "db.not_found");
}

TEST_F(StoreTest, Sessions_FilterBySubject) {
  const auto a = store->insert_subject("A", "");
  const auto b = store->insert_subject("B", "");
  store->insert_session(a.id, std::nullopt, json::object());
  store->insert_session(b.id, std::nullopt, json::object());
  store->insert_session(a.id, std::nullopt, json::object());
  EXPECT_EQ(store->sessions(std::nullopt, {}).items.size(), 3u);
  const auto pa = store->sessions(a.id, {});
  ASSERT_EQ(pa.items.size(), 2u);
  EXPECT_LT(pa.items[0].id, pa.items[1].id);
  EXPECT_EQ(store->sessions(b.id, {}).items.size(), 1u);
}

// --- trials, steps ----------------------------------------------------------------------------
TEST_F(StoreTest, Trial_InsertFinishAndFilter) {
  const auto a = store->insert_subject("A", "");
  const auto b = store->insert_subject("B", "");
  const auto sa = store->insert_session(a.id, std::nullopt, json::object());
  const auto sb = store->insert_session(b.id, std::nullopt, json::object());
  const auto t1 = store->insert_trial(make_trial(sa.id, a.id, "proposed", "single", 0));
  store->insert_trial(make_trial(sa.id, a.id, "dav", "single", 1));
  store->insert_trial(make_trial(sa.id, a.id, "dv", "multi", 0));
  store->insert_trial(make_trial(sb.id, b.id, "proposed", "multi", 0));
  EXPECT_EQ(t1.status, "running");
  EXPECT_TRUE(t1.metrics.is_null());
  EXPECT_FALSE(t1.end_t_s);
  EXPECT_EQ(t1.targets, json::array({json::array({100.0, 200.0})}));

  store->finish_trial(t1.id, "hit", json{{"time_s", 7.5}}, 17.5);
  const auto f = *store->trial(t1.id);
  EXPECT_EQ(f.status, "hit");
  EXPECT_DOUBLE_EQ(*f.end_t_s, 17.5);
  EXPECT_DOUBLE_EQ(f.metrics["time_s"].get<double>(), 7.5);

  auto count = [&](TrialFilter tf) { return store->trials(tf, {}).items.size(); };
  EXPECT_EQ(count({}), 4u);
  EXPECT_EQ(count({a.id, std::nullopt, std::nullopt, std::nullopt, std::nullopt}), 3u);
  EXPECT_EQ(count({std::nullopt, sb.id, std::nullopt, std::nullopt, std::nullopt}), 1u);
  EXPECT_EQ(count({std::nullopt, std::nullopt, std::string("proposed"), std::nullopt, std::nullopt}), 2u);
  EXPECT_EQ(count({std::nullopt, std::nullopt, std::nullopt, std::string("multi"), std::nullopt}), 2u);
  EXPECT_EQ(count({a.id, std::nullopt, std::string("dv"), std::string("multi"), std::nullopt}), 1u);
  EXPECT_EQ(count({std::nullopt, std::nullopt, std::nullopt, std::nullopt, std::string("hit")}), 1u);
  EXPECT_EQ(count({b.id, sa.id, std::nullopt, std::nullopt, std::nullopt}), 0u);

  EXPECT_THROW(store->insert_trial(make_trial(sa.id, a.id, "magic")), reach::InvalidArgument);
  EXPECT_THROW(store->finish_trial(t1.id, "running", nullptr, 1.0), reach::InvalidArgument);
  EXPECT_EQ(error_code_of([&] { store->insert_trial(make_trial(sa.id, b.id)); }), "db.constraint");
  EXPECT_EQ(error_code_of([&] { store->insert_trial(make_trial(999, a.id)); }), "db.constraint");
  EXPECT_EQ(error_code_of([&] { store->finish_trial(999, "hit", nullptr, 1.0); }), "db.not_found");
}

TEST_F(StoreTest, Steps_RoundTripEveryColumnInKOrder) {
  const auto a = store->insert_subject("A", "");
  const auto s = store->insert_session(a.id, std::nullopt, json::object());
  const auto t = store->insert_trial(make_trial(s.id, a.id));
  Step skipped = make_step(t.id, 2);
  skipped.cls = -1;
  skipped.alpha = std::nan("");
  skipped.rho = {};
  store->insert_steps({make_step(t.id, 1), skipped, make_step(t.id, 0)});
  const auto got = store->steps(t.id);
  ASSERT_EQ(got.size(), 3u);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(got[k].k, k);
  const Step want = make_step(t.id, 1);
  const Step& g = got[1];
  EXPECT_EQ(g.trial_id, t.id);
  EXPECT_DOUBLE_EQ(g.t_s, want.t_s);
  EXPECT_EQ(g.cls, want.cls);
  EXPECT_EQ(g.rho, want.rho);
  for (auto [x, y] : {std::pair{g.alpha, want.alpha}, {g.d, want.d}, {g.speed_px_s, want.speed_px_s},
                      {g.vx_px_s, want.vx_px_s}, {g.vy_px_s, want.vy_px_s}, {g.cursor_x_px, want.cursor_x_px},
                      {g.cursor_y_px, want.cursor_y_px}, {g.target_x_px, want.target_x_px},
                      {g.target_y_px, want.target_y_px}, {g.tcp_x_mm, want.tcp_x_mm}, {g.tcp_y_mm, want.tcp_y_mm},
                      {g.tcp_z_mm, want.tcp_z_mm}, {g.projected_x_mm, want.projected_x_mm},
                      {g.projected_y_mm, want.projected_y_mm}, {g.tracking_error_mm, want.tracking_error_mm}})
    EXPECT_DOUBLE_EQ(x, y);
  EXPECT_EQ(g.gaze, want.gaze);
  EXPECT_EQ(g.gaze_changes, want.gaze_changes);
  EXPECT_EQ(got[2].cls, -1);
  EXPECT_TRUE(std::isnan(got[2].alpha));
  EXPECT_TRUE(got[2].rho.empty());
  EXPECT_TRUE(store->steps(t.id + 1).empty());
}

TEST_F(StoreTest, InsertSteps_BadRowRollsBackTheWholeBatch) {
  const auto a = store->insert_subject("A", "");
  const auto s = store->insert_session(a.id, std::nullopt, json::object());
  const auto t = store->insert_trial(make_trial(s.id, a.id));
  EXPECT_EQ(error_code_of([&] { store->insert_steps({make_step(t.id, 0), make_step(t.id + 50, 1)}); }),
            "db.constraint");
  EXPECT_TRUE(store->steps(t.id).empty());
  EXPECT_EQ(error_code_of([&] { store->insert_steps({make_step(t.id, 0), make_step(t.id, 0)}); }),
            "db.constraint");  // (trial_id, k) is the key
  EXPECT_TRUE(store->steps(t.id).empty());
}

// --- frame reports, events --------------------------------------------------------------------
TEST_F(StoreTest, FrameReportsAndEvents_RoundTrip) {
  const auto a = store->insert_subject("A", "");
  const auto s = store->insert_session(a.id, std::nullopt, json::object());
  store->insert_frame_report({s.id, 59.94, 3600, 2, json{{"mean", 16.68}, {"p99", 17.1}}, ""});
  const auto fr = store->frame_reports(s.id);
  ASSERT_EQ(fr.size(), 1u);
  EXPECT_DOUBLE_EQ(fr[0].refresh_hz, 59.94);
  EXPECT_EQ(fr[0].frames, 3600);
  EXPECT_EQ(fr[0].dropped, 2);
  EXPECT_DOUBLE_EQ(fr[0].intervals_ms["p99"].get<double>(), 17.1);
  EXPECT_FALSE(fr[0].created_utc.empty());

  const auto e = store->insert_event({0, std::nullopt, "info", "server.started", "hello", json{{"pid", 1}}, ""});
  EXPECT_GT(e.id, 0);
  EXPECT_FALSE(e.session_id);
  store->insert_events({{0, s.id, "warning", "eeg.stalled", "gap", json::object(), ""},
                        {0, s.id, "error", "arm.stopped", "", json::object(), ""}});
  EXPECT_EQ(store->events(std::nullopt, {}).items.size(), 3u);
  const auto se = store->events(s.id, {});
  ASSERT_EQ(se.items.size(), 2u);
  EXPECT_EQ(se.items[0].kind, "eeg.stalled");
  EXPECT_EQ(se.items[1].level, "error");
  EXPECT_THROW(store->insert_event({0, std::nullopt, "fatal", "x", "", json::object(), ""}), reach::InvalidArgument);
}

// --- pagination -------------------------------------------------------------------------------
TEST_F(StoreTest, Pagination_WalksEveryItemOnceAndEndsWithoutNext) {
  std::vector<std::int64_t> ids;
  for (int i = 0; i < 7; ++i) ids.push_back(store->insert_subject(std::string("S") += std::to_string(i), "").id);
  std::vector<std::int64_t> seen;
  PageRequest req{0, 3};
  int pages = 0;
  for (;;) {
    const auto p = store->subjects(req);
    ++pages;
    for (const auto& s : p.items) seen.push_back(s.id);
    if (!p.next) break;
    EXPECT_EQ(*p.next, p.items.back().id);
    req.after_id = *p.next;
  }
  EXPECT_EQ(seen, ids);
  EXPECT_EQ(pages, 3);  // 3 + 3 + 1

  // Exactly a page: no next (limit + 1 was fetched to know).
  const auto exact = store->subjects({ids[3], 3});
  EXPECT_EQ(exact.items.size(), 3u);
  EXPECT_FALSE(exact.next);
  EXPECT_TRUE(store->subjects({ids.back(), 50}).items.empty());
  EXPECT_FALSE(store->subjects({ids.back(), 50}).next);
  EXPECT_EQ(store->subjects({0, 1}).items.size(), 1u);
  EXPECT_EQ(store->subjects({0, 500}).items.size(), 7u);
}

TEST_F(StoreTest, Pagination_LimitOutside1To500_IsInvalidArgumentNamingLimit) {
  for (int bad : {0, -1, 501}) {
    try {
      store->subjects({0, bad});
      FAIL() << bad;
    } catch (const reach::InvalidArgument& e) {
      EXPECT_EQ(e.param(), "limit");
    }
  }
  EXPECT_THROW(store->trials({}, {0, 0}), reach::InvalidArgument);
  EXPECT_THROW(store->events(std::nullopt, {0, 1000}), reach::InvalidArgument);
  EXPECT_THROW(store->subjects({-5, 10}), reach::InvalidArgument);
}

TEST_F(StoreTest, Pagination_TrialsWithFilter_PagesWithinTheFilter) {
  const auto a = store->insert_subject("A", "");
  const auto s = store->insert_session(a.id, std::nullopt, json::object());
  for (int i = 0; i < 10; ++i) store->insert_trial(make_trial(s.id, a.id, i % 2 ? "dav" : "proposed", "single", i));
  TrialFilter f;
  f.method = "dav";
  auto p1 = store->trials(f, {0, 3});
  ASSERT_EQ(p1.items.size(), 3u);
  ASSERT_TRUE(p1.next);
  auto p2 = store->trials(f, {*p1.next, 3});
  ASSERT_EQ(p2.items.size(), 2u);
  EXPECT_FALSE(p2.next);
  for (const auto& t : p2.items) EXPECT_EQ(t.method, "dav");
}

// --- latencies --------------------------------------------------------------------------------
TEST_F(StoreTest, WriteLatencies_OnePerWriteTakenOnce) {
  store->take_write_latencies_s();
  const auto a = store->insert_subject("A", "");
  store->update_subject(a.id, std::nullopt, std::string("x"));
  store->subject(a.id);  // a read: not counted
  const auto l = store->take_write_latencies_s();
  ASSERT_EQ(l.size(), 2u);
  for (double s : l) {
    EXPECT_GE(s, 0.0);
    EXPECT_LT(s, 5.0);
  }
  EXPECT_TRUE(store->take_write_latencies_s().empty());
}

TEST_F(StoreTest, ReadOnly_WritesFailUnwritableReadsGoOn) {
  const auto a = store->insert_subject("A", "");
  store->set_read_only(true);
  EXPECT_EQ(error_code_of([&] { store->insert_subject("B", ""); }), "db.unwritable");
  EXPECT_TRUE(store->subject(a.id));
  store->set_read_only(false);
  EXPECT_NO_THROW(store->insert_subject("B", ""));
}

TEST_F(StoreTest, OpenReadOnly_ReadsALiveFileWithoutRecoveringOrWriting) {
  const auto a = store->insert_subject("A", "");
  const auto ses = store->insert_session(a.id, std::nullopt, json::object());
  store->set_session_state(ses.id, "running");
  const auto t = store->insert_trial(make_trial(ses.id, a.id));
  // The writer (a running server) keeps its connection; a reader must not abort its trial.
  auto reader = Store::open_read_only(file);
  EXPECT_EQ(reader->trial(t.id)->status, "running");
  EXPECT_EQ(reader->session(ses.id)->state, "running");
  EXPECT_EQ(reader->schema_version(), Store::newest_migration());
  EXPECT_EQ(error_code_of([&] { reader->insert_subject("B", ""); }), "db.unwritable");
  store->finish_trial(t.id, "hit", json::object(), 3.0);
  EXPECT_EQ(reader->trial(t.id)->status, "hit");  // sees what the writer commits
  EXPECT_EQ(error_code_of([&] { Store::open_read_only(dir.path / "missing.db"); }), "db.open_failed");
  EXPECT_FALSE(fs::exists(dir.path / "missing.db"));
}

TEST_F(StoreTest, OpenReadOnly_OlderSchema_IsRefusedNamingBothVersions) {
  store.reset();
  raw_exec(file, "DELETE FROM schema_version WHERE version = " + std::to_string(Store::newest_migration()));
  try {
    Store::open_read_only(file);
    FAIL() << "an older file was opened to read";
  } catch (const DbError& e) {
    EXPECT_EQ(e.code(), "db.schema_mismatch");
    EXPECT_NE(std::string(e.what()).find(std::to_string(Store::newest_migration() - 1)), std::string::npos) << e.what();
  }
}

// --- crash recovery ---------------------------------------------------------------------------
TEST_F(StoreTest, Recovery_AfterAKilledProcess_AbortsWhatRanAndKeepsItsSteps) {
  store.reset();
  // A child process opens the file, starts everything and dies without closing anything.
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    try {
      auto s = Store::open(file);
      const auto a = s->insert_subject("A", "");
      const auto ses = s->insert_session(a.id, std::nullopt, json::object());
      s->set_session_state(ses.id, "running");
      const auto paused = s->insert_session(a.id, std::nullopt, json::object());
      s->set_session_state(paused.id, "running");
      s->set_session_state(paused.id, "paused");
      s->insert_session(a.id, std::nullopt, json::object());  // created, never started: kept
      Trial t;
      t.session_id = ses.id;
      t.subject_id = a.id;
      t.method = "proposed";
      t.task = "single";
      t.start_t_s = 10.0;
      const auto done = s->insert_trial(t);
      s->finish_trial(done.id, "hit", json{{"ok", 1}}, 12.0);
      const auto running = s->insert_trial(t);
      Step st;
      st.trial_id = running.id;
      st.k = 0;
      st.t_s = 0.5;
      Step st2 = st;
      st2.k = 1;
      st2.t_s = 1.0;
      s->insert_steps({st, st2});
      s->insert_trial(t);  // running, no steps
      s->insert_calibration(a.id, json::object());
    } catch (...) {
      _exit(2);
    }
    _exit(0);  // no destructors: the connection is never closed
  }
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0);

  store = Store::open(file);
  const auto& r = store->open_report();
  EXPECT_EQ(r.trials_aborted, 2);
  EXPECT_EQ(r.sessions_aborted, 2);
  EXPECT_EQ(r.calibrations_failed, 1);

  const auto trials = store->trials({}, {}).items;
  ASSERT_EQ(trials.size(), 3u);
  EXPECT_EQ(trials[0].status, "hit");
  EXPECT_DOUBLE_EQ(*trials[0].end_t_s, 12.0);
  EXPECT_EQ(trials[1].status, "aborted");
  EXPECT_TRUE(trials[1].metrics.is_null());
  EXPECT_DOUBLE_EQ(*trials[1].end_t_s, 11.0);  // start 10 s + last step at 1.0 s of trial time
  EXPECT_EQ(store->steps(trials[1].id).size(), 2u);
  EXPECT_EQ(trials[2].status, "aborted");
  EXPECT_DOUBLE_EQ(*trials[2].end_t_s, 10.0);  // no step: its start

  const auto sessions = store->sessions(std::nullopt, {}).items;
  ASSERT_EQ(sessions.size(), 3u);
  EXPECT_EQ(sessions[0].state, "aborted");
  EXPECT_TRUE(sessions[0].ended_utc);
  EXPECT_EQ(sessions[0].error["code"], "server.restarted");
  EXPECT_EQ(sessions[1].state, "aborted");
  EXPECT_EQ(sessions[2].state, "created");
  EXPECT_FALSE(sessions[2].ended_utc);

  const auto cal = store->calibrations(sessions[0].subject_id, {}).items;
  ASSERT_EQ(cal.size(), 1u);
  EXPECT_EQ(cal[0].status, "failed");
  EXPECT_EQ(cal[0].error["code"], "server.restarted");
  EXPECT_TRUE(cal[0].finished_utc);
  EXPECT_EQ(store->integrity_check(), "ok");

  // Nothing left to recover the next time.
  store.reset();
  store = Store::open(file);
  EXPECT_EQ(store->open_report().trials_aborted, 0);
  EXPECT_EQ(store->open_report().sessions_aborted, 0);
  EXPECT_EQ(store->open_report().calibrations_failed, 0);
}

TEST_F(StoreTest, WriteLatencies_BufferIsBounded) {
  for (int i = 0; i < 4200; ++i) store->insert_event({0, std::nullopt, "info", "test.tick", "", json::object(), ""});
  EXPECT_EQ(store->take_write_latencies_s().size(), 4096u);  // the oldest fell out
}

TEST(StoreErrors, ResultCodes_MapToTheDbErrorReasons) {
  using reach::db::detail::reason_for;
  EXPECT_EQ(reason_for(SQLITE_CONSTRAINT_UNIQUE), "constraint");
  EXPECT_EQ(reason_for(SQLITE_CONSTRAINT_FOREIGNKEY), "constraint");
  EXPECT_EQ(reason_for(SQLITE_FULL), "unwritable");
  EXPECT_EQ(reason_for(SQLITE_READONLY), "unwritable");
  EXPECT_EQ(reason_for(SQLITE_READONLY_DBMOVED), "unwritable");
  EXPECT_EQ(reason_for(SQLITE_IOERR_WRITE), "unwritable");
  EXPECT_EQ(reason_for(SQLITE_CANTOPEN), "unwritable");
  EXPECT_EQ(reason_for(SQLITE_BUSY), "busy");
  EXPECT_EQ(reason_for(SQLITE_BUSY_SNAPSHOT), "busy");
  EXPECT_EQ(reason_for(SQLITE_ERROR), "sql");
  EXPECT_EQ(reason_for(SQLITE_MISMATCH), "sql");
}
