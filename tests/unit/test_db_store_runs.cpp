// The store on both engines (continued from test_db_store.cpp, which instantiates StoreTest for
// both): sessions, trials, steps, frame reports and events, pagination, write latencies,
// read-only opening, the recovery of what a killed process left running; and what only the
// PostgreSQL engine does (an unreachable server, a dropped connection, constraint messages).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "store_test.hpp"

namespace fs = std::filesystem;
using namespace reach::db;
using nlohmann::json;
using namespace reach::testing;

// --- sessions ---------------------------------------------------------------------------------
TEST_P(StoreTest, Session_StatesSetTheirTimes) {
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

TEST_P(StoreTest, Sessions_FilterBySubject) {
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
TEST_P(StoreTest, Trial_InsertFinishAndFilter) {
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

TEST_P(StoreTest, Steps_RoundTripEveryColumnInKOrder) {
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

TEST_P(StoreTest, InsertSteps_BadRowRollsBackTheWholeBatch) {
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
TEST_P(StoreTest, FrameReportsAndEvents_RoundTrip) {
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
TEST_P(StoreTest, Pagination_WalksEveryItemOnceAndEndsWithoutNext) {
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

TEST_P(StoreTest, Pagination_LimitOutside1To500_IsInvalidArgumentNamingLimit) {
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

TEST_P(StoreTest, Pagination_TrialsWithFilter_PagesWithinTheFilter) {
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
TEST_P(StoreTest, WriteLatencies_OnePerWriteTakenOnce) {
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

TEST_P(StoreTest, ReadOnly_WritesFailUnwritableReadsGoOn) {
  const auto a = store->insert_subject("A", "");
  store->set_read_only(true);
  EXPECT_EQ(error_code_of([&] { store->insert_subject("B", ""); }), "db.unwritable");
  EXPECT_TRUE(store->subject(a.id));
  store->set_read_only(false);
  EXPECT_NO_THROW(store->insert_subject("B", ""));
}

TEST_P(StoreTest, OpenReadOnly_ReadsALiveFileWithoutRecoveringOrWriting) {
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
  EXPECT_EQ(error_code_of([&] { Store::open_read_only(db.missing()); }), "db.open_failed");
  EXPECT_FALSE(db.exists(db.missing()));
}

TEST_P(StoreTest, OpenReadOnly_OlderSchema_IsRefusedNamingBothVersions) {
  store.reset();
  db.exec("DELETE FROM schema_version WHERE version = " + std::to_string(Store::newest_migration()));
  try {
    Store::open_read_only(file);
    FAIL() << "an older file was opened to read";
  } catch (const DbError& e) {
    EXPECT_EQ(e.code(), "db.schema_mismatch");
    EXPECT_NE(std::string(e.what()).find(std::to_string(Store::newest_migration() - 1)), std::string::npos) << e.what();
  }
}

// --- crash recovery ---------------------------------------------------------------------------
TEST_P(StoreTest, Recovery_AfterAKilledProcess_AbortsWhatRanAndKeepsItsSteps) {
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

TEST_P(StoreTest, WriteLatencies_BufferIsBounded) {
  for (int i = 0; i < 4200; ++i) store->insert_event({0, std::nullopt, "info", "test.tick", "", json::object(), ""});
  EXPECT_EQ(store->take_write_latencies_s().size(), 4096u);  // the oldest fell out
}

// --- PostgreSQL only --------------------------------------------------------------------------
TEST(PostgresqlStoreTest, Open_UnreachableServer_IsOpenFailedNamingTheUrlWithoutItsPassword) {
  reach::testing::TempDir dir;  // a socket directory with no server in it
  const std::string url = "postgresql://reach:s3cret@/reach?host=" + dir.path().string();
  for (bool read_only : {false, true}) {
    try {
      if (read_only) Store::open_read_only(url);
      else Store::open(url);
      FAIL() << "opened " << url;
    } catch (const DbError& e) {
      const std::string msg = e.what();
      EXPECT_EQ(e.code(), "db.open_failed");
      EXPECT_NE(msg.find("postgresql://reach:***@/reach?host=" + dir.path().string()), std::string::npos) << msg;
      EXPECT_EQ(msg.find("s3cret"), std::string::npos) << msg;
    }
  }
}

TEST(PostgresqlStoreTest, ConnectionLost_IsUnwritableThenTheStoreReconnects) {
  TestDb db(Backend::postgresql);
  auto store = Store::open(db.target());
  const auto a = store->insert_subject("A", "");
  // The server ends the store's connection (as a restart does).
  db.exec("SELECT pg_terminate_backend(pid) FROM pg_stat_activity WHERE datname = current_database()"
          " AND pid <> pg_backend_pid()");
  EXPECT_EQ(error_code_of([&] { store->insert_subject("B", ""); }), "db.unwritable");
  EXPECT_EQ(store->insert_subject("B", "").code, "B");  // the next call connects again
  EXPECT_EQ(store->subject(a.id)->code, "A");
}

TEST(PostgresqlStoreTest, Constraints_NameWhatFailedAsOnSqlite) {
  TestDb db(Backend::postgresql);
  auto store = Store::open(db.target());
  const auto a = store->insert_subject("A", "");
  const auto s = store->insert_session(a.id, std::nullopt, json::object());
  Trial t;
  t.session_id = s.id;
  t.subject_id = a.id;
  t.method = "proposed";
  t.task = "single";
  const auto trial = store->insert_trial(t);
  Step step;
  step.trial_id = trial.id;
  try {
    store->insert_steps({step, step});
    FAIL();
  } catch (const DbError& e) {
    EXPECT_EQ(std::string(e.what()), "insert_steps: UNIQUE constraint failed: steps.trial_id, steps.k");
  }
  try {
    store->insert_session(999, std::nullopt, json::object());
    FAIL();
  } catch (const DbError& e) {
    EXPECT_EQ(std::string(e.what()), "insert_session: FOREIGN KEY constraint failed");
  }
}
