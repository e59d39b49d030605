#pragma once
// One writer thread for the data the session loops produce as they run (steps, events):
// enqueue() never blocks on the database (either engine); the thread drains the queue into
// batched transactions every flush_interval_s or max_batch records, so a crash loses at most
// the last batch.
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "reach/db/store.hpp"

namespace reach::db {

struct WriterParams {
  double flush_interval_s = 0.2;
  int max_batch = 256;           // records per transaction
  int max_queue = 100000;        // records waiting; beyond it enqueue() reports a drop
};

class StepWriter {
public:
  // on_error is called (on the writer thread) with the DbError of a failed batch; the batch is
  // kept and retried at the next flush, so nothing is lost while the database comes back.
  StepWriter(Store& store, WriterParams params = {},
             std::function<void(const DbError&)> on_error = {});
  ~StepWriter();  // flushes what is queued, then stops the thread

  bool enqueue(Step step);    // false: queue full (the record is dropped and counted)
  bool enqueue(Event event);
  void flush();               // blocks until everything enqueued so far is written (or failed)
  std::int64_t dropped() const;
  std::int64_t pending() const;
  bool healthy() const;       // false after a failed batch until a batch succeeds again

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace reach::db
