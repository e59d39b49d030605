// Step-batch write latency of the store on each engine: Store::insert_steps of one batch, as
// the StepWriter thread commits it (one transaction), timed call by call; p50 and p99 printed
// as `name: value unit`. SQLite: a file under /tmp (WAL, synchronous=NORMAL, as the service
// runs it). PostgreSQL: a server of its own on a Unix socket (tests/support/pg_test_server.sh
// with the server's durable defaults), once with synchronous_commit on (every commit waits for
// its WAL flush, PostgreSQL's default) and once off (a crash of the machine may lose the last
// commits, never corrupt: what SQLite's synchronous=NORMAL promises).
//   reach_db_bench [--batches N]   (default 300 per batch size, after 20 unmeasured)
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "pg_test_server.hpp"
#include "reach/db/store.hpp"

namespace {

using namespace reach;
namespace fs = std::filesystem;

constexpr int kWarmup = 20;

struct Figures {
  double p50_ms, p99_ms;
};

Figures percentiles(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  auto at = [&](double q) { return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5)]; };
  return {at(0.50) * 1e3, at(0.99) * 1e3};
}

// A step with every stored column set (the measured values non-NaN, so none is NULL).
db::Step make_step(std::int64_t trial, int k) {
  db::Step s;
  s.trial_id = trial;
  s.k = k;
  for (const auto& f : core::step_fields()) {
    if (f.real) s.*f.real = 0.5 * (k + 1);
    else if (f.integer) s.*f.integer = k % 4;
    else s.*f.values = {0.11, 0.22, 0.33, 0.44};
  }
  return s;
}

// Times `batches` calls of insert_steps with `size` steps each, on a new trial of a new subject.
Figures time_batches(db::Store& store, const std::string& code, int size, int batches) {
  const auto subject = store.insert_subject(code, "");
  const auto session = store.insert_session(subject.id, std::nullopt, nlohmann::json::object());
  db::Trial t;
  t.session_id = session.id;
  t.subject_id = subject.id;
  t.method = "proposed";
  t.task = "single";
  const auto trial = store.insert_trial(t);
  std::vector<double> seconds;
  int k = 0;
  for (int b = 0; b < kWarmup + batches; ++b) {
    std::vector<db::Step> batch;
    for (int i = 0; i < size; ++i) batch.push_back(make_step(trial.id, k++));
    const auto t0 = std::chrono::steady_clock::now();
    store.insert_steps(batch);
    const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (b >= kWarmup) seconds.push_back(dt);
  }
  return percentiles(seconds);
}

void report(const std::string& engine, db::Store& store, int batches) {
  for (int size : {1, 32, 256}) {
    const Figures f = time_batches(store, engine + std::to_string(size), size, batches);
    std::printf("db_step_batch_%d_%s_p50: %.3f ms\n", size, engine.c_str(), f.p50_ms);
    std::printf("db_step_batch_%d_%s_p99: %.3f ms\n", size, engine.c_str(), f.p99_ms);
    std::fflush(stdout);
  }
}

}  // namespace

int main(int argc, char** argv) {
  int batches = 300;
  for (int i = 1; i + 1 < argc; ++i)
    if (std::string(argv[i]) == "--batches") batches = std::max(1, std::atoi(argv[i + 1]));

  char tmpl[] = "/tmp/reach_db_bench_XXXXXX";
  if (!mkdtemp(tmpl)) return 1;
  const fs::path dir(tmpl);
  int status = 0;
  try {
    auto sqlite = db::Store::open(dir / "bench.db");
    report("sqlite", *sqlite, batches);
  } catch (const std::exception& e) {
    std::printf("db_step_batch_sqlite: failed (%s)\n", e.what());
    status = 1;
  }

  reach::testing::PgTestServer server(/*durable=*/true);
  if (server.url().empty()) {
    std::printf("db_step_batch_postgresql: failed (no PostgreSQL server: %s)\n", server.error().c_str());
    status = 1;
  } else {
    try {
      // The server's maintenance database: a fresh cluster, used by nothing else.
      auto pg = db::Store::open(server.url());
      report("postgresql", *pg, batches);
      pg.reset();
      auto pg_async = db::Store::open(server.url() + "&options=-csynchronous_commit%3Doff");
      report("postgresql_async_commit", *pg_async, batches);
    } catch (const std::exception& e) {
      std::printf("db_step_batch_postgresql: failed (%s)\n", e.what());
      status = 1;
    }
  }
  std::error_code ec;
  fs::remove_all(dir, ec);
  return status;
}
