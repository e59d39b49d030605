#include "reach/db/writer.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <optional>
#include <thread>
#include <variant>

namespace reach::db {

namespace {
using Clock = std::chrono::steady_clock;
constexpr auto kGiveUpAfter = std::chrono::seconds(2);       // destructor: stop retrying after this
constexpr auto kStopRetry = std::chrono::milliseconds(50);   // retry delay while stopping
using Record = std::variant<Step, Event>;
}  // namespace

struct StepWriter::Impl {
  Impl(Store& s, WriterParams p, std::function<void(const DbError&)> cb)
      : store(s), params(p), on_error(std::move(cb)) {}

  Store& store;
  const WriterParams params;
  const std::function<void(const DbError&)> on_error;

  mutable std::mutex mu;
  std::condition_variable wake;     // → the writer thread
  std::condition_variable settled;  // → flush() callers
  std::deque<Record> queue;
  std::size_t in_flight = 0;        // records taken by the thread and not yet settled
  std::uint64_t enqueued = 0;       // records accepted so far
  std::uint64_t settled_n = 0;      // records written (or given up) so far; FIFO, so a prefix
  std::uint64_t failures = 0;       // failed batch attempts so far
  std::uint64_t flush_target = 0;  // flush() wants the records before this one settled
  bool retry_now = false;           // flush() asks a failing batch to be retried at once
  bool stopping = false;
  bool exited = false;
  Clock::time_point give_up_at{};
  std::atomic<std::int64_t> dropped{0};
  std::atomic<bool> healthy{true};
  std::thread thread;

  bool enqueue(Record r) {
    std::lock_guard lk(mu);
    if (stopping || queue.size() + in_flight >= static_cast<std::size_t>(params.max_queue)) {
      dropped.fetch_add(1);
      return false;
    }
    queue.push_back(std::move(r));
    ++enqueued;
    if (queue.size() == static_cast<std::size_t>(params.max_batch)) wake.notify_one();
    return true;
  }

  void report(const DbError& e) {
    if (!on_error) return;
    try {
      on_error(e);
    } catch (...) {  // a throwing callback must not end the writer
    }
  }

  // A record that can never be written (a foreign key to a deleted trial, a bad level) must
  // not block the queue forever: write the batch one record at a time and drop those.
  // Returns the number settled (written or dropped) from the front; stops at a transient error.
  std::size_t salvage(std::vector<Step>& steps, std::vector<Event>& events, std::optional<DbError>& err) {
    std::size_t n = 0;
    auto one = [&](auto& v, auto write) -> bool {
      while (!v.empty()) {
        try {
          write(v.front());
        } catch (const DbError& e) {
          if (e.code() != "db.constraint") {
            err = e;
            return false;
          }
          dropped.fetch_add(1);
        } catch (const InvalidArgument&) {
          dropped.fetch_add(1);
        }
        v.erase(v.begin());
        ++n;
      }
      return true;
    };
    err.reset();
    if (one(steps, [&](const Step& s) { store.insert_steps({s}); }))
      one(events, [&](const Event& e) { store.insert_events({e}); });
    return n;
  }

  void run() {
    std::vector<Step> steps;    // the batch in flight, kept across failed attempts
    std::vector<Event> events;
    bool streak = false;        // inside a run of failed attempts (the callback fired once)
    std::unique_lock lk(mu);
    for (;;) {
      const auto interval = std::chrono::duration<double>(params.flush_interval_s);
      if (steps.empty() && events.empty()) {
        if (!stopping)
          wake.wait_for(lk, interval, [&] {
            return stopping || flush_target > settled_n ||
                   queue.size() >= static_cast<std::size_t>(params.max_batch);
          });
        if (queue.empty()) {
          if (stopping) break;
          continue;
        }
        for (int i = 0; i < params.max_batch && !queue.empty(); ++i) {
          if (auto* s = std::get_if<Step>(&queue.front())) steps.push_back(std::move(*s));
          else events.push_back(std::move(std::get<Event>(queue.front())));
          queue.pop_front();
        }
        in_flight = steps.size() + events.size();
      } else {
        // Retrying a failed batch: at the next flush interval, or soon when stopping / asked.
        // (retry_now is consumed, so a flush during an outage costs one attempt, not a spin.)
        wake.wait_for(lk, stopping ? std::chrono::duration<double>(kStopRetry) : interval,
                      [&] { return retry_now; });
        retry_now = false;
      }
      lk.unlock();

      std::size_t written = 0;
      std::optional<DbError> err;
      try {
        if (!steps.empty()) {
          store.insert_steps(steps);  // one transaction
          written += steps.size();
          steps.clear();
        }
        if (!events.empty()) {
          store.insert_events(events);
          written += events.size();
          events.clear();
        }
      } catch (const DbError& e) {
        err = e;
      } catch (const InvalidArgument& e) {
        err = DbError("constraint", std::string("step_writer: ") + e.what());
      } catch (const std::exception& e) {
        err = DbError("sql", std::string("step_writer: ") + e.what());
      }
      if (err && err->code() == "db.constraint") {
        const DbError first = *err;
        written += salvage(steps, events, err);
        if (!err) report(first);  // the batch went through without its bad records
      }
      if (err) {
        if (!streak) report(*err);  // once per failure streak
        streak = true;
        healthy.store(false);
      } else {
        streak = false;
        healthy.store(true);
      }

      lk.lock();
      in_flight -= written;
      settled_n += written;
      if (err) ++failures;
      if (err && stopping && Clock::now() >= give_up_at) {
        // Bounded shutdown: what is still unwritten is lost; say how much.
        const std::size_t lost = steps.size() + events.size() + queue.size();
        steps.clear();
        events.clear();
        queue.clear();
        in_flight = 0;
        settled_n += lost;
        dropped.fetch_add(static_cast<std::int64_t>(lost));
        settled.notify_all();
        lk.unlock();
        report(DbError(err->code().substr(3), "step_writer: gave up at shutdown with " + std::to_string(lost) +
                                                  " records unwritten: " + err->what()));
        lk.lock();
        break;
      }
      settled.notify_all();
    }
    exited = true;
    settled.notify_all();
  }
};

StepWriter::StepWriter(Store& store, WriterParams params, std::function<void(const DbError&)> on_error)
    : impl_(std::make_unique<Impl>(store, params, std::move(on_error))) {
  require_positive("flush_interval_s", params.flush_interval_s);
  require_within("max_batch", params.max_batch, 1, 100000);
  require_within("max_queue", params.max_queue, 1, 100000000);
  impl_->thread = std::thread([this] { impl_->run(); });
}

StepWriter::~StepWriter() {
  {
    std::lock_guard lk(impl_->mu);
    impl_->stopping = true;
    impl_->give_up_at = Clock::now() + kGiveUpAfter;
  }
  impl_->wake.notify_one();
  impl_->thread.join();
}

bool StepWriter::enqueue(Step step) { return impl_->enqueue(std::move(step)); }
bool StepWriter::enqueue(Event event) { return impl_->enqueue(std::move(event)); }

void StepWriter::flush() {
  std::unique_lock lk(impl_->mu);
  const std::uint64_t target = impl_->enqueued;
  const std::uint64_t failures0 = impl_->failures;
  if (impl_->settled_n >= target) return;
  impl_->flush_target = std::max(impl_->flush_target, target);
  impl_->retry_now = true;
  impl_->wake.notify_one();
  // Written, or an attempt failed after the call (the batch stays queued for the retry).
  impl_->settled.wait(lk, [&] {
    return impl_->settled_n >= target || impl_->failures > failures0 || impl_->exited;
  });
}

std::int64_t StepWriter::dropped() const { return impl_->dropped.load(); }

std::int64_t StepWriter::pending() const {
  std::lock_guard lk(impl_->mu);
  return static_cast<std::int64_t>(impl_->queue.size() + impl_->in_flight);
}

bool StepWriter::healthy() const { return impl_->healthy.load(); }

}  // namespace reach::db
