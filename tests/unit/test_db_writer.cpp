// StepWriter on both engines (SQLite files, databases on a real PostgreSQL server): batching
// from several threads, flush, a database another connection keeps locked (or switched
// read-only), bad records, and a bounded shutdown.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <mutex>
#include <thread>

#include "pg_test_db.hpp"
#include "reach/db/writer.hpp"

namespace fs = std::filesystem;
using namespace reach::db;
using nlohmann::json;
using namespace std::chrono_literals;
using reach::testing::Backend;
using reach::testing::TestDb;

namespace {

template <class P> bool wait_until(P pred, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (!pred()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(5ms);
  }
  return true;
}

// Collects what on_error reported, from the writer thread.
struct Errors {
  std::mutex mu;
  std::vector<std::pair<std::string, std::string>> seen;  // code, message
  std::function<void(const DbError&)> callback() {
    return [this](const DbError& e) {
      std::lock_guard lk(mu);
      seen.emplace_back(e.code(), e.what());
    };
  }
  std::size_t count() {
    std::lock_guard lk(mu);
    return seen.size();
  }
  std::pair<std::string, std::string> at(std::size_t i) {
    std::lock_guard lk(mu);
    return seen.at(i);
  }
};

class WriterTest : public ::testing::TestWithParam<Backend> {
protected:
  TestDb db{GetParam()};
  std::string file = db.target();
  std::unique_ptr<Store> store = open_store();
  std::int64_t subject = store->insert_subject("S01", "").id;
  std::int64_t session = store->insert_session(subject, std::nullopt, json::object()).id;

  std::unique_ptr<Store> open_store() {
    StoreOptions o;
    o.busy_timeout_ms = 50;  // a locked file fails fast, so the tests do not wait seconds
    return Store::open(file, o);
  }
  std::int64_t new_trial() {
    Trial t;
    t.session_id = session;
    t.subject_id = subject;
    t.method = "proposed";
    t.task = "single";
    return store->insert_trial(t).id;
  }
  static Step step(std::int64_t trial, int k) {
    Step s;
    s.trial_id = trial;
    s.k = k;
    s.t_s = 0.5 * (k + 1);
    s.cls = k % 4;
    s.rho = {0.1, 0.2, 0.3, 0.4};
    return s;
  }
  Event event(const std::string& kind) { return {0, session, "info", kind, "", json::object(), ""}; }
};

}  // namespace

TEST_P(WriterTest, StepWriter_TenThousandStepsFromTwoThreads_AllLandInBatches) {
  const std::int64_t t1 = new_trial(), t2 = new_trial();
  store->take_write_latencies_s();
  Errors errors;
  StepWriter w(*store, {0.05, 256, 100000}, errors.callback());
  auto producer = [&](std::int64_t trial) {
    for (int k = 0; k < 5000; ++k) {
      EXPECT_TRUE(w.enqueue(step(trial, k)));
      if (k % 1000 == 0) {
        EXPECT_TRUE(w.enqueue(event("test.mark")));
      }
    }
  };
  std::thread a(producer, t1), b(producer, t2);
  a.join();
  b.join();
  w.flush();
  EXPECT_EQ(w.pending(), 0);
  EXPECT_EQ(w.dropped(), 0);
  EXPECT_TRUE(w.healthy());
  EXPECT_EQ(errors.count(), 0u);
  const auto s1 = store->steps(t1), s2 = store->steps(t2);
  ASSERT_EQ(s1.size(), 5000u);
  ASSERT_EQ(s2.size(), 5000u);
  for (int k = 0; k < 5000; ++k) ASSERT_EQ(s1[k].k, k);
  EXPECT_EQ(store->events(session, {0, 500}).items.size(), 10u);
  // Batched: ~10 010 records in transactions of up to 256, far fewer than one per record.
  const auto tx = store->take_write_latencies_s().size();
  EXPECT_GE(tx, 10010u / 256u);
  EXPECT_LT(tx, 1000u);
  EXPECT_EQ(store->integrity_check(), "ok");
}

TEST_P(WriterTest, StepWriter_Flush_WritesBeforeTheIntervalEnds) {
  const std::int64_t t = new_trial();
  StepWriter w(*store, {60.0, 256, 1000});  // the timer alone would wait a minute
  for (int k = 0; k < 5; ++k) w.enqueue(step(t, k));
  EXPECT_EQ(w.pending(), 5);
  const auto t0 = std::chrono::steady_clock::now();
  w.flush();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 2s);
  EXPECT_EQ(store->steps(t).size(), 5u);
  EXPECT_EQ(w.pending(), 0);
  w.flush();  // nothing queued: returns at once
}

TEST_P(WriterTest, StepWriter_FullBatch_IsWrittenWithoutWaitingForTheTimer) {
  const std::int64_t t = new_trial();
  StepWriter w(*store, {60.0, 10, 1000});
  for (int k = 0; k < 10; ++k) w.enqueue(step(t, k));
  EXPECT_TRUE(wait_until([&] { return store->steps(t).size() == 10; }, 3000ms));
}

TEST_P(WriterTest, StepWriter_QueueFull_DropsAndCounts) {
  const std::int64_t t = new_trial();
  StepWriter w(*store, {60.0, 256, 5});
  int accepted = 0;
  for (int k = 0; k < 8; ++k) accepted += w.enqueue(step(t, k)) ? 1 : 0;
  EXPECT_EQ(accepted, 5);
  EXPECT_EQ(w.dropped(), 3);
  w.flush();
  EXPECT_EQ(store->steps(t).size(), 5u);
}

TEST_P(WriterTest, StepWriter_LockedDatabase_TurnsUnhealthyThenWritesEverythingWhenFreed) {
  const std::int64_t t = new_trial();
  Errors errors;
  StepWriter w(*store, {0.02, 256, 100000}, errors.callback());
  const auto lock = db.write_lock();
  for (int k = 0; k < 20; ++k) w.enqueue(step(t, k));
  w.flush();  // returns on the failed attempt instead of hanging
  EXPECT_TRUE(wait_until([&] { return !w.healthy(); }, 3000ms));
  ASSERT_GE(errors.count(), 1u);
  EXPECT_EQ(errors.at(0).first, "db.busy");
  EXPECT_NE(errors.at(0).second.find("insert_steps"), std::string::npos) << errors.at(0).second;
  std::this_thread::sleep_for(300ms);  // several more retries fail...
  EXPECT_EQ(errors.count(), 1u);       // ... but the streak is reported once
  EXPECT_EQ(w.pending(), 20);
  EXPECT_TRUE(store->steps(t).empty());  // reads go on meanwhile

  lock->release();
  EXPECT_TRUE(wait_until([&] { return w.healthy(); }, 3000ms));
  w.flush();
  EXPECT_EQ(store->steps(t).size(), 20u);
  EXPECT_EQ(w.pending(), 0);
  EXPECT_EQ(w.dropped(), 0);
  EXPECT_EQ(errors.count(), 1u);
}

TEST_P(WriterTest, StepWriter_ReadOnlyDatabase_ReportsUnwritableAndRecovers) {
  const std::int64_t t = new_trial();
  Errors errors;
  StepWriter w(*store, {0.02, 256, 100000}, errors.callback());
  store->set_read_only(true);
  for (int k = 0; k < 7; ++k) w.enqueue(step(t, k));
  w.enqueue(event("test.mark"));
  EXPECT_TRUE(wait_until([&] { return errors.count() >= 1; }, 3000ms));
  EXPECT_FALSE(w.healthy());
  EXPECT_EQ(errors.at(0).first, "db.unwritable");
  store->set_read_only(false);
  EXPECT_TRUE(wait_until([&] { return w.healthy() && w.pending() == 0; }, 3000ms));
  EXPECT_EQ(store->steps(t).size(), 7u);
  EXPECT_EQ(store->events(session, {}).items.size(), 1u);
}

TEST_P(WriterTest, StepWriter_RecordThatCanNeverBeWritten_IsDroppedAndTheRestLands) {
  const std::int64_t t = new_trial();
  Errors errors;
  StepWriter w(*store, {60.0, 256, 1000}, errors.callback());
  w.enqueue(step(t, 0));
  w.enqueue(step(t + 1000, 0));  // no such trial: a foreign key failure, forever
  w.enqueue(step(t, 1));
  w.flush();
  EXPECT_EQ(store->steps(t).size(), 2u);
  EXPECT_EQ(w.dropped(), 1);
  EXPECT_EQ(w.pending(), 0);
  EXPECT_TRUE(w.healthy());
  ASSERT_EQ(errors.count(), 1u);
  EXPECT_EQ(errors.at(0).first, "db.constraint");
}

TEST_P(WriterTest, StepWriter_Destructor_FlushesWhatIsQueued) {
  const std::int64_t t = new_trial();
  {
    StepWriter w(*store, {60.0, 256, 1000});
    for (int k = 0; k < 100; ++k) w.enqueue(step(t, k));
  }
  EXPECT_EQ(store->steps(t).size(), 100u);
}

TEST_P(WriterTest, StepWriter_DestructorOnLockedDatabase_GivesUpWithinBoundAndSays) {
  const std::int64_t t = new_trial();
  Errors errors;
  const auto lock = db.write_lock();
  const auto t0 = std::chrono::steady_clock::now();
  {
    StepWriter w(*store, {60.0, 256, 1000}, errors.callback());
    for (int k = 0; k < 3; ++k) w.enqueue(step(t, k));
  }
  const auto took = std::chrono::steady_clock::now() - t0;
  EXPECT_GE(took, 1500ms);  // it did retry
  EXPECT_LT(took, 4s);      // and did not hang
  ASSERT_GE(errors.count(), 2u);  // the failure, then the give-up
  const auto last = errors.at(errors.count() - 1);
  EXPECT_NE(last.second.find("gave up"), std::string::npos) << last.second;
  EXPECT_NE(last.second.find("3 records"), std::string::npos) << last.second;
  lock->release();
  EXPECT_TRUE(store->steps(t).empty());
}

TEST_P(WriterTest, StepWriter_BadParams_AreInvalidArgument) {
  EXPECT_THROW(StepWriter(*store, {0.0, 256, 1000}), reach::InvalidArgument);
  EXPECT_THROW(StepWriter(*store, {0.1, 0, 1000}), reach::InvalidArgument);
}

INSTANTIATE_TEST_SUITE_P(, WriterTest, ::testing::ValuesIn(reach::testing::kBackends), reach::testing::BackendName());
