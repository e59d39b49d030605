#pragma once
// A fair gate for CPU-bound background work: at most `slots` holders at once, waiters served
// first come, first served. Fast sessions pass it in slices (a quarter second of session time
// each), so twenty of them progress round-robin on the cores left free while realtime loops
// and the network never wait behind a crowd of runnable background threads (with more runnable
// threads than cores, one preempted while holding a malloc or queue lock keeps a realtime loop
// waiting for many time slices: measured 0.5 s of step jitter with 20 unbounded fast sessions).
#include <condition_variable>
#include <cstdint>
#include <mutex>

namespace reach::service {

class FairGate {
public:
  explicit FairGate(int slots) : free_(slots < 1 ? 1 : slots) {}
  void acquire() {
    std::unique_lock lock(mutex_);
    const std::uint64_t ticket = next_ticket_++;
    cv_.wait(lock, [&] { return free_ > 0 && ticket == serving_; });
    ++serving_;
    --free_;
    cv_.notify_all();  // the next ticket may also fit
  }
  void release() {
    std::lock_guard lock(mutex_);
    ++free_;
    cv_.notify_all();
  }

private:
  std::mutex mutex_;
  std::condition_variable cv_;
  int free_;
  std::uint64_t next_ticket_ = 0, serving_ = 0;
};

}  // namespace reach::service
