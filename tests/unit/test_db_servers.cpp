// Several servers on one database, on both engines: each server's row and heartbeat, the owner
// its sessions, calibrations and experiments name, the recovery of a silent server's work by
// exactly one survivor, a restart that ends only its own work, and the admin token bootstrapped
// once among servers starting together.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "store_test.hpp"

using namespace reach::db;
using nlohmann::json;
using namespace reach::testing;
using namespace std::chrono_literals;

namespace {

std::unique_ptr<Store> open_as(const std::string& target, const std::string& server_id) {
  StoreOptions o;
  o.server_id = server_id;
  return Store::open(target, o);
}

// A running session of the subject on this store, with a running trial of two steps.
struct RunningWork {
  Session session;
  Trial trial;
};
RunningWork start_work(Store& s, std::int64_t subject_id) {
  RunningWork w;
  w.session = s.insert_session(subject_id, std::nullopt, json::object());
  s.set_session_state(w.session.id, "running");
  Trial t;
  t.session_id = w.session.id;
  t.subject_id = subject_id;
  t.method = "proposed";
  t.task = "single";
  t.start_t_s = 4.0;
  w.trial = s.insert_trial(t);
  Step a;
  a.trial_id = w.trial.id;
  a.k = 0;
  a.t_s = 0.5;
  Step b = a;
  b.k = 1;
  b.t_s = 1.0;
  s.insert_steps({a, b});
  return w;
}

// Two registered servers "a" and "b" on the target, and a subject.
struct TwoServers {
  std::unique_ptr<Store> a, b;
  Subject subject;
};
TwoServers two_servers(const std::string& target) {
  TwoServers t{open_as(target, "a"), open_as(target, "b"), {}};
  t.a->register_server("");
  t.b->register_server("");
  t.subject = t.a->insert_subject("S01", "");
  return t;
}

}  // namespace

TEST_P(StoreTest, Servers_RegisterHeartbeatAndUnregister) {
  auto a = open_as(file, "station-a:8080");
  a->register_server("http://station-a:8080");
  const auto row = a->server("station-a:8080");
  ASSERT_TRUE(row);
  EXPECT_EQ(row->public_url, "http://station-a:8080");
  EXPECT_EQ(row->started_utc, row->heartbeat_utc);
  std::this_thread::sleep_for(5ms);
  EXPECT_TRUE(a->heartbeat());
  EXPECT_GT(a->server("station-a:8080")->heartbeat_utc, row->heartbeat_utc);
  // A restart replaces the row.
  a->register_server("http://a.lab:8080");
  ASSERT_EQ(a->servers().size(), 1u);
  EXPECT_EQ(a->servers()[0].public_url, "http://a.lab:8080");
  a->unregister_server();
  EXPECT_TRUE(a->servers().empty());
  EXPECT_FALSE(a->heartbeat()) << "a heartbeat without a row says so";
  // Without a server id there is no row to write.
  EXPECT_EQ(error_code_of([&] { store->register_server("http://x"); }), "db.sql");
}

TEST_P(StoreTest, Owner_IsTheServerThatInsertedTheRow) {
  auto a = open_as(file, "a");
  const auto subj = a->insert_subject("S01", "");
  EXPECT_EQ(a->insert_session(subj.id, std::nullopt, json::object()).owner, "a");
  EXPECT_EQ(a->calibration(a->insert_calibration(subj.id, json::object()).id)->owner, "a");
  EXPECT_EQ(a->experiment(a->insert_experiment(json::object()).id)->owner, "a");
  const Recording r{.subject_id = subj.id, .origin = "upload", .format = "gdf", .path = "recordings/u.gdf", .bytes = 1,
                    .sha256_hex = std::string(64, 'b'), .srate_hz = 256, .n_channels = 8, .n_samples = 1};
  EXPECT_EQ(a->recording(a->insert_recording(r).id)->owner, "a");
  // Read through another server, the same.
  auto b = open_as(file, "b");
  EXPECT_EQ(b->sessions(subj.id, {}).items.at(0).owner, "a");
  // A store without a server id writes no owner.
  EXPECT_FALSE(store->insert_session(subj.id, std::nullopt, json::object()).owner);
}

TEST_P(StoreTest, RecoverSilentServers_EndsTheSilentServersWorkOnceAndKeepsItsSteps) {
  auto dead = open_as(file, "dead");
  auto b = open_as(file, "b");
  auto c = open_as(file, "c");
  dead->register_server("http://dead");
  b->register_server("http://b");
  c->register_server("http://c");
  const auto subj = dead->insert_subject("S01", "");
  const RunningWork lost = start_work(*dead, subj.id);
  const auto lost_cal = dead->insert_calibration(subj.id, json::object());
  const auto lost_exp = dead->insert_experiment(json::object());
  const RunningWork alive = start_work(*b, subj.id);

  // "dead" has been silent for 300 ms; b and c beat just before they sweep with a 200 ms limit.
  std::this_thread::sleep_for(300ms);
  ASSERT_TRUE(b->heartbeat());
  ASSERT_TRUE(c->heartbeat());
  // b and c sweep at once: only one of them recovers the dead server.
  std::vector<SilentServer> by_b, by_c;
  std::atomic<bool> go{false};
  std::thread tb([&] {
    while (!go) std::this_thread::yield();
    by_b = b->recover_silent_servers(200ms);
  });
  std::thread tc([&] {
    while (!go) std::this_thread::yield();
    by_c = c->recover_silent_servers(200ms);
  });
  go = true;
  tb.join();
  tc.join();
  ASSERT_EQ(by_b.size() + by_c.size(), 1u) << "b recovered " << by_b.size() << ", c " << by_c.size();
  const SilentServer& got = by_b.empty() ? by_c[0] : by_b[0];
  EXPECT_EQ(got.server.id, "dead");
  EXPECT_EQ(got.server.public_url, "http://dead");
  EXPECT_EQ(got.recovered.trials_aborted, 1);
  EXPECT_EQ(got.recovered.sessions_aborted, 1);
  EXPECT_EQ(got.recovered.calibrations_failed, 1);
  EXPECT_EQ(got.recovered.experiments_failed, 1);

  const auto t = b->trial(lost.trial.id);
  EXPECT_EQ(t->status, "aborted");
  EXPECT_DOUBLE_EQ(*t->end_t_s, 5.0);  // start 4 s + the last step at 1 s
  EXPECT_EQ(b->steps(lost.trial.id).size(), 2u);
  const auto s = b->session(lost.session.id);
  EXPECT_EQ(s->state, "aborted");
  EXPECT_EQ(s->error["code"], "server.lost");
  EXPECT_NE(s->error["message"].get<std::string>().find("dead"), std::string::npos) << s->error;
  EXPECT_EQ(b->calibration(lost_cal.id)->error["code"], "server.lost");
  EXPECT_EQ(b->experiment(lost_exp.id)->status, "failed");
  // The survivors' own work runs on; the dead server learns at its next heartbeat.
  EXPECT_EQ(b->session(alive.session.id)->state, "running");
  EXPECT_EQ(b->trial(alive.trial.id)->status, "running");
  EXPECT_FALSE(dead->heartbeat());
  ASSERT_EQ(b->servers().size(), 2u);
  // Silent in their turn, b and c: b's sweep finds c, never itself.
  std::this_thread::sleep_for(300ms);
  const auto later = b->recover_silent_servers(200ms);
  ASSERT_EQ(later.size(), 1u);
  EXPECT_EQ(later[0].server.id, "c");
  EXPECT_EQ(later[0].recovered.sessions_aborted, 0);
}

TEST_P(StoreTest, RecoverSilentServers_LeavesServersThatHeartbeat) {
  auto [a, b, subj] = two_servers(file);
  const RunningWork w = start_work(*a, subj.id);
  for (int i = 0; i < 5; ++i) {
    std::this_thread::sleep_for(20ms);
    ASSERT_TRUE(a->heartbeat());
    EXPECT_TRUE(b->recover_silent_servers(200ms).empty());
  }
  EXPECT_EQ(b->session(w.session.id)->state, "running");
}

TEST_P(StoreTest, Open_WithServerId_EndsOnlyItsOwnAndUnownedWork) {
  auto [a, b, subj] = two_servers(file);
  const RunningWork mine = start_work(*a, subj.id);
  const RunningWork theirs = start_work(*b, subj.id);
  auto gone = open_as(file, "gone");  // a server that has no row (declared dead meanwhile)
  const RunningWork orphan = start_work(*gone, subj.id);
  const RunningWork unowned = start_work(*store, subj.id);  // written without a server id

  a.reset();  // "a" restarts
  a = open_as(file, "a");
  const auto& r = a->open_report();
  EXPECT_EQ(r.sessions_aborted, 3);
  EXPECT_EQ(r.trials_aborted, 3);
  EXPECT_EQ(a->session(mine.session.id)->state, "aborted");
  EXPECT_EQ(a->session(mine.session.id)->error["code"], "server.restarted");
  EXPECT_EQ(a->session(unowned.session.id)->state, "aborted");
  EXPECT_EQ(a->session(orphan.session.id)->state, "aborted");
  EXPECT_EQ(a->session(theirs.session.id)->state, "running") << "b is alive: its session is not a's to end";
  EXPECT_EQ(a->trial(theirs.trial.id)->status, "running");
}

TEST_P(StoreTest, AdminToken_TwoServersStartingTogether_BootstrapOne) {
  auto a = open_as(file, "a");
  auto b = open_as(file, "b");
  std::optional<Token> by_a, by_b;
  std::atomic<bool> go{false};
  std::thread ta([&] {
    while (!go) std::this_thread::yield();
    by_a = a->insert_admin_token_if_none("first start", "00", "aa");
  });
  std::thread tb([&] {
    while (!go) std::this_thread::yield();
    by_b = b->insert_admin_token_if_none("first start", "11", "bb");
  });
  go = true;
  ta.join();
  tb.join();
  EXPECT_NE(by_a.has_value(), by_b.has_value()) << "exactly one server bootstraps the admin token";
  ASSERT_EQ(store->active_tokens().size(), 1u);
  EXPECT_EQ(store->active_tokens()[0].role, "admin");
  // With every admin token revoked, the next start makes one again; an operator's token does
  // not count as one.
  store->insert_token("operator", "op", "22", "cc");
  ASSERT_TRUE(store->revoke_token(store->active_tokens()[0].id));
  const auto again = a->insert_admin_token_if_none("admin tokens all revoked", "33", "dd");
  ASSERT_TRUE(again);
  EXPECT_EQ(again->role, "admin");
  EXPECT_FALSE(b->insert_admin_token_if_none("x", "44", "ee"));
}
