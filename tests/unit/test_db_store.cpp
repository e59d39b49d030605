// The store on both engines, SQLite files under /tmp and databases on a real PostgreSQL server:
// opening and migrations, subjects, tokens, recordings, calibrations, experiments and models;
// the engines' error mappings. Sessions, trials, steps, pagination, read-only opening and crash
// recovery are in test_db_store_runs.cpp; both files share the fixture of store_test.hpp.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <thread>

#include "postgresql.hpp"  // db/src: the private result-code mappings
#include "sqlite.hpp"
#include "store_test.hpp"

namespace fs = std::filesystem;
using namespace reach::db;
using nlohmann::json;
using namespace reach::testing;

namespace {

// Copies the migrations of `from` whose file name sorts before `before` into `to`.
void copy_migrations(const fs::path& from, const fs::path& to, const std::string& before = "9999") {
  for (const auto& m : fs::directory_iterator(from))
    if (m.path().filename().string() < before) fs::copy_file(m.path(), to / m.path().filename());
}

}  // namespace

// --- opening and migrations -------------------------------------------------------------------
TEST_P(StoreTest, Open_EmptyFile_AppliesEveryMigration) {
  EXPECT_TRUE(db.exists(file));  // the parent directory was created too
  EXPECT_EQ(store->open_report().schema_version_before, 0);
  EXPECT_EQ(store->schema_version(), Store::newest_migration());
  EXPECT_GE(Store::newest_migration(), 1);
  EXPECT_EQ(db.count("SELECT MAX(version) FROM schema_version"), Store::newest_migration());
  for (const char* table : {"subjects", "tokens", "recordings", "calibrations", "models", "sessions", "trials",
                            "steps", "frame_reports", "events", "experiments"})
    EXPECT_TRUE(db.table_exists(table)) << table;
  EXPECT_EQ(store->integrity_check(), "ok");
}

TEST_P(StoreTest, Open_EnforcesForeignKeys) {
  // Foreign keys are enforced on the store's connection (SQLite: PRAGMA foreign_keys).
  EXPECT_EQ(error_code_of([&] { store->insert_session(12345, std::nullopt, json::object()); }), "db.constraint");
}

TEST(SqliteStoreTest, Open_SetsWal) {
  TestDb db(Backend::sqlite);
  const std::string file = db.target();
  const auto store = Store::open(file);
  EXPECT_TRUE(fs::exists(file + "-wal"));
  // journal_mode is persistent in the file: a fresh connection sees it.
  sqlite3* conn = nullptr;
  ASSERT_EQ(sqlite3_open(file.c_str(), &conn), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(conn, "PRAGMA journal_mode", -1, &st, nullptr);
  ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
  EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)), "wal");
  sqlite3_finalize(st);
  sqlite3_close(conn);
}

TEST_P(StoreTest, Open_TwoProcessesAtOnce_MigrateOnce) {
  // Two servers starting on one new database: each migration is applied once, both open.
  const std::string fresh = db.another("race");
  std::unique_ptr<Store> a, b;
  std::string err;
  std::thread other([&] {
    try {
      b = Store::open(fresh);
    } catch (const std::exception& e) {
      err = e.what();
    }
  });
  a = Store::open(fresh);
  other.join();
  ASSERT_TRUE(b) << err;
  EXPECT_EQ(a->schema_version(), Store::newest_migration());
  EXPECT_EQ(b->schema_version(), Store::newest_migration());
  EXPECT_EQ(db.count_on(fresh, "SELECT COUNT(*) FROM schema_version"), Store::newest_migration());
  const auto s = a->insert_subject("S01", "");
  EXPECT_EQ(b->subject(s.id)->code, "S01");
}

TEST_P(StoreTest, Open_Twice_IsIdempotent) {
  const auto s = store->insert_subject("S01", "first");
  store.reset();
  store = Store::open(file);
  EXPECT_EQ(store->open_report().schema_version_before, Store::newest_migration());
  EXPECT_EQ(store->schema_version(), Store::newest_migration());
  EXPECT_EQ(db.count("SELECT COUNT(*) FROM schema_version"), Store::newest_migration());
  ASSERT_TRUE(store->subject(s.id));
  EXPECT_EQ(store->subject(s.id)->code, "S01");
  EXPECT_EQ(store->open_report().trials_aborted + store->open_report().sessions_aborted +
                store->open_report().calibrations_failed,
            0);
}

TEST_P(StoreTest, Open_NewerSchemaThanProgram_IsRefusedNamingBothVersions) {
  store.reset();
  db.exec("INSERT INTO schema_version (version, name, applied_utc) VALUES (99, '0099_future.sql', 'x')");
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

TEST_P(StoreTest, Migration4_KeepsEveryRecordingAndTheCalibrationsLinksToThem) {
  // A store at schema version 3 (before session recordings), with a calibration's recording.
  reach::testing::TempDir mig;
  copy_migrations(db.migrations_dir(), mig.path(), "0004");
  const std::string f = db.another("v3");
  std::int64_t subject_id = 0;
  {
    StoreOptions o;
    o.migrations_dir = mig.path();
    auto old = Store::open(f, o);
    ASSERT_EQ(old->schema_version(), 3);
    subject_id = old->insert_subject("V3", "").id;
  }
  // The recording and calibration rows as version 3 had them (this program's inserts write
  // newer columns).
  const std::string subj = std::to_string(subject_id);
  db.exec_on(f, "INSERT INTO recordings (subject_id, origin, format, path, bytes, sha256_hex, srate_hz, n_channels,"
                " n_samples, meta, created_utc) VALUES (" + subj + ", 'calibration', 'reach-f32',"
                " 'recordings/calibration-1.json', 1234, '" + std::string(64, 'a') + "', 512, 9, 100, '{}',"
                " '2026-12-01T00:00:00.000Z')");
  const std::int64_t rec_id = db.count_on(f, "SELECT MAX(id) FROM recordings");
  db.exec_on(f, "INSERT INTO calibrations (subject_id, status, request, progress, recording_id, created_utc)"
                " VALUES (" + subj + ", 'done', '{}', '{}', " + std::to_string(rec_id) + ", '2026-12-01T00:00:00.000Z')");
  const std::int64_t cal_id = db.count_on(f, "SELECT MAX(id) FROM calibrations");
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

TEST_P(StoreTest, Open_FailingMigration_RollsBackOnlyThatMigration) {
  reach::testing::TempDir mig;
  // The real migrations, then two of the test's own.
  copy_migrations(db.migrations_dir(), mig.path());
  const int n = Store::newest_migration();
  auto name = [&](int v, const char* what) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%04d_%s.sql", v, what);
    return mig / buf;
  };
  std::ofstream(name(n + 1, "a")) << "CREATE TABLE a (x INTEGER);\n";
  std::ofstream(name(n + 2, "b")) << "CREATE TABLE b (x INTEGER);\nSELEC nonsense;\n";
  const std::string f2 = db.another("custom");
  StoreOptions o;
  o.migrations_dir = mig.path();
  try {
    Store::open(f2, o);
    FAIL() << "the bad migration was accepted";
  } catch (const DbError& e) {
    EXPECT_EQ(e.code(), "db.migration_failed");
    EXPECT_NE(std::string(e.what()).find(name(n + 2, "b").filename().string()), std::string::npos) << e.what();
  }
  EXPECT_EQ(db.count_on(f2, "SELECT MAX(version) FROM schema_version"), n + 1);
  EXPECT_TRUE(db.table_exists_on(f2, "a"));
  EXPECT_FALSE(db.table_exists_on(f2, "b"));
  // Fixed, it applies on the next open.
  std::ofstream(name(n + 2, "b"), std::ios::trunc) << "CREATE TABLE b (x INTEGER);\n";
  auto s = Store::open(f2, o);
  EXPECT_EQ(s->open_report().schema_version_before, n + 1);
  EXPECT_EQ(s->schema_version(), n + 2);
  EXPECT_TRUE(db.table_exists_on(f2, "b"));
}

TEST(SqliteStoreTest, Open_NotADatabase_IsOpenFailed) {
  reach::testing::TempDir dir;
  const fs::path junk = dir / "junk.db";
  std::ofstream(junk) << std::string(8192, 'x');
  EXPECT_EQ(error_code_of([&] { Store::open(junk); }), "db.open_failed");
}

TEST(StoreUtc, UtcNow_IsIso8601WithMillisecondsAndZ) {
  EXPECT_TRUE(std::regex_match(utc_now(), std::regex(R"(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}Z)"))) << utc_now();
}

// --- subjects ---------------------------------------------------------------------------------
TEST_P(StoreTest, Subject_InsertGetUpdate_RoundTrips) {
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

TEST_P(StoreTest, Subject_DuplicateCode_IsConstraintNamingTheColumn) {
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

TEST_P(StoreTest, Subject_EmptyCode_IsInvalidArgument) {
  EXPECT_THROW(store->insert_subject("", ""), reach::InvalidArgument);
}

TEST_P(StoreTest, DeleteSubject_RemovesEverythingThatBelongsToIt) {
  const auto a = store->insert_subject("A", "");
  const auto b = store->insert_subject("B", "");
  for (const auto& s : {a, b}) {
    const Recording r{.subject_id = s.id, .origin = "calibration", .format = "reach-f32", .path = "rec/x.f32"};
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
    EXPECT_EQ(db.count(std::string("SELECT COUNT(*) FROM ") + table), 1) << table << " keeps only B's row";
  EXPECT_EQ(db.count("SELECT COUNT(*) FROM steps"), 2);
  EXPECT_EQ(db.count("SELECT COUNT(*) FROM events"), 1);
  EXPECT_EQ(db.count("SELECT COUNT(*) FROM trials WHERE subject_id = " + std::to_string(a.id)), 0);
  EXPECT_EQ(store->trials({}, {}).items.size(), 1u);
  EXPECT_EQ(store->integrity_check(), "ok");
  if (db.backend() == Backend::sqlite) {  // PostgreSQL checks every key as it writes
    EXPECT_EQ(db.count("SELECT COUNT(*) FROM pragma_foreign_key_check"), 0);
  }
}

// --- tokens -----------------------------------------------------------------------------------
TEST_P(StoreTest, Token_InsertListRevoke) {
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
TEST_P(StoreTest, Recording_InsertGetList) {
  const auto s = store->insert_subject("S01", "");
  Recording r{.subject_id = s.id, .origin = "upload", .format = "gdf", .path = "uploads/a.gdf", .bytes = 123456789012,
              .sha256_hex = "ab12", .srate_hz = 256.0, .n_channels = 8, .n_samples = 76800,
              .meta = json{{"file_name", "a.gdf"}, {"channels", {"O1", "Oz"}}}};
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
TEST_P(StoreTest, Calibration_RunsProgressesAndFinishes) {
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

TEST_P(StoreTest, Experiment_RunsProgressesFinishesAndRecovers) {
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
TEST_P(StoreTest, Model_VersionsCountPerSubjectAndOneIsActive) {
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
  EXPECT_EQ(db.count("SELECT COUNT(*) FROM models WHERE active = 1"), 2);
  // The file itself refuses a second active model.
  store.reset();
  EXPECT_EQ(db.error_reason("UPDATE models SET active = 1 WHERE id = " + std::to_string(m2.id)), "constraint");
}

TEST_P(StoreTest, Model_NoneActive_WhenNoneWasActivated) {
  const auto a = store->insert_subject("A", "");
  EXPECT_FALSE(store->active_model(a.id));
  store->insert_model(a.id, std::nullopt, json::object(), false);
  EXPECT_FALSE(store->active_model(a.id));
  EXPECT_EQ(error_code_of([&] { store->insert_model(999, std::nullopt, json::object(), true); }), "db.constraint");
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

TEST(StoreErrors, SqlStates_MapToTheDbErrorReasons) {
  using reach::db::detail::reason_for_sqlstate;
  EXPECT_EQ(reason_for_sqlstate("23505"), "constraint");  // unique_violation
  EXPECT_EQ(reason_for_sqlstate("23503"), "constraint");  // foreign_key_violation
  EXPECT_EQ(reason_for_sqlstate("23514"), "constraint");  // check_violation
  EXPECT_EQ(reason_for_sqlstate("40001"), "busy");        // serialization_failure
  EXPECT_EQ(reason_for_sqlstate("40P01"), "busy");        // deadlock_detected
  EXPECT_EQ(reason_for_sqlstate("55P03"), "busy");        // lock_not_available (lock_timeout)
  EXPECT_EQ(reason_for_sqlstate("53100"), "unwritable");  // disk_full
  EXPECT_EQ(reason_for_sqlstate("53300"), "unwritable");  // too_many_connections
  EXPECT_EQ(reason_for_sqlstate("08006"), "unwritable");  // connection_failure
  EXPECT_EQ(reason_for_sqlstate("57P01"), "unwritable");  // admin_shutdown
  EXPECT_EQ(reason_for_sqlstate("25006"), "unwritable");  // read_only_sql_transaction
  EXPECT_EQ(reason_for_sqlstate("42601"), "sql");         // syntax_error
  EXPECT_EQ(reason_for_sqlstate(""), "sql");
}

TEST(StoreErrors, SqliteParameters_AreRenumberedForPostgresqlInOrderOfUseOutsideQuotes) {
  std::vector<int> slot_of;
  EXPECT_EQ(reach::db::detail::renumber_parameters("SELECT a FROM t WHERE b = ?2 AND c = '?1' AND d = ?12 OR e = ?2",
                                                   slot_of),
            "SELECT a FROM t WHERE b = $1 AND c = '?1' AND d = $2 OR e = $1");
  ASSERT_EQ(slot_of.size(), 13u);
  EXPECT_EQ(slot_of[2], 1);
  EXPECT_EQ(slot_of[12], 2);
  EXPECT_EQ(slot_of[1], 0);
}

TEST(StoreTargets, Redacted_HidesThePasswordOnly) {
  EXPECT_EQ(redacted_target("var/reach.db"), "var/reach.db");
  EXPECT_EQ(redacted_target("postgresql://reach:s3cret@db.lab:5433/reach?sslmode=require"),
            "postgresql://reach:***@db.lab:5433/reach?sslmode=require");
  EXPECT_EQ(redacted_target("postgres://reach@/reach?host=/run/postgresql"), "postgres://reach@/reach?host=/run/postgresql");
  EXPECT_EQ(redacted_target("postgresql:///reach?host=/tmp&password=s3cret&user=x"),
            "postgresql:///reach?host=/tmp&password=***&user=x");
}

TEST(StoreMigrations, BothDialects_HaveTheSameNumberedFiles) {
  auto names = [](const char* dialect) {
    std::vector<std::string> out;
    for (const auto& f : fs::directory_iterator(fs::path(REACH_SOURCE_DIR) / "db/migrations" / dialect))
      out.push_back(f.path().filename().string());
    std::sort(out.begin(), out.end());
    return out;
  };
  EXPECT_EQ(names("sqlite"), names("postgresql"));
  EXPECT_EQ(names("sqlite").size(), static_cast<std::size_t>(Store::newest_migration()));
}

// Every StoreTest case of both files, once per engine.
INSTANTIATE_TEST_SUITE_P(, StoreTest, ::testing::ValuesIn(reach::testing::kBackends), reach::testing::BackendName());
