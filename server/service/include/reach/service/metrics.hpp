#pragma once
// A small Prometheus registry: counters, gauges and histograms with fixed buckets, rendered in
// the text exposition format (version 0.0.4). Thread-safe; observe() is lock-free on the hot
// path's counters (atomics) and takes a short mutex only for histograms.
#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace reach::service {

class Histogram {
public:
  explicit Histogram(std::vector<double> upper_bounds);  // ascending; +Inf is implicit
  void observe(double value);
  struct Snapshot {
    std::vector<double> bounds;
    std::vector<std::uint64_t> cumulative;  // per bound, then +Inf last
    double sum = 0.0;
    std::uint64_t count = 0;
  };
  Snapshot snapshot() const;
  // The q-quantile (0..1) estimated from the buckets (linear inside a bucket), NaN when empty.
  double quantile(double q) const;

private:
  mutable std::mutex mutex_;
  std::vector<double> bounds_;
  std::vector<std::uint64_t> counts_;  // per bucket (not cumulative), +Inf last
  double sum_ = 0.0;
  std::uint64_t count_ = 0;
};

class Metrics {
public:
  // Register once (at start); names follow Prometheus conventions (reach_..._total, _seconds).
  std::atomic<std::int64_t>& counter(const std::string& name, const std::string& help);
  std::atomic<std::int64_t>& gauge(const std::string& name, const std::string& help);
  // A gauge computed at render time (e.g. open connections from the server's stats).
  void gauge_fn(const std::string& name, const std::string& help, std::function<double()> value, bool counter = false);
  Histogram& histogram(const std::string& name, const std::string& help, std::vector<double> upper_bounds);
  std::string render() const;

private:
  struct Entry {
    std::string help, type;
    std::unique_ptr<std::atomic<std::int64_t>> value;
    std::unique_ptr<Histogram> histogram;
    std::function<double()> fn;
  };
  // The counter or gauge `name` (created at 0 on first use), typed and described for render().
  std::atomic<std::int64_t>& atomic_entry(const std::string& name, const std::string& help, const char* type);
  mutable std::mutex mutex_;
  std::map<std::string, Entry> entries_;
};

// Latency buckets, seconds: 50 µs … 5 s.
std::vector<double> latency_buckets_s();
// Log-spaced bounds from lo to hi with per_decade bounds in each factor of ten (fine enough
// for p50/p99 estimates within ~12 % at 20 per decade).
std::vector<double> log_buckets(double lo, double hi, int per_decade);

}  // namespace reach::service
