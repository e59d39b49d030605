#include "reach/service/metrics.hpp"

#include <cmath>
#include <limits>
#include <sstream>

#include "reach/core/errors.hpp"

namespace reach::service {

Histogram::Histogram(std::vector<double> upper_bounds) : bounds_(std::move(upper_bounds)), counts_(bounds_.size() + 1, 0) {
  for (std::size_t i = 1; i < bounds_.size(); ++i)
    if (!(bounds_[i] > bounds_[i - 1])) throw InvalidArgument("upper_bounds", "not ascending", "strictly ascending bounds");
}

void Histogram::observe(double value) {
  if (!std::isfinite(value)) return;
  std::size_t i = 0;
  while (i < bounds_.size() && value > bounds_[i]) ++i;
  std::lock_guard lock(mutex_);
  ++counts_[i];
  sum_ += value;
  ++count_;
}

Histogram::Snapshot Histogram::snapshot() const {
  std::lock_guard lock(mutex_);
  Snapshot s;
  s.bounds = bounds_;
  std::uint64_t acc = 0;
  for (std::uint64_t c : counts_) s.cumulative.push_back(acc += c);
  s.sum = sum_;
  s.count = count_;
  return s;
}

double Histogram::quantile(double q) const {
  const Snapshot s = snapshot();
  if (s.count == 0) return std::numeric_limits<double>::quiet_NaN();
  const double rank = q * static_cast<double>(s.count);
  for (std::size_t i = 0; i < s.cumulative.size(); ++i) {
    if (static_cast<double>(s.cumulative[i]) >= rank) {
      if (i == s.bounds.size()) return s.bounds.empty() ? 0.0 : s.bounds.back();  // in +Inf: the last bound
      const double lo = i == 0 ? 0.0 : s.bounds[i - 1];
      const double below = i == 0 ? 0.0 : static_cast<double>(s.cumulative[i - 1]);
      const double in_bucket = static_cast<double>(s.cumulative[i]) - below;
      return lo + (s.bounds[i] - lo) * (in_bucket > 0 ? (rank - below) / in_bucket : 1.0);
    }
  }
  return s.bounds.back();
}

std::atomic<std::int64_t>& Metrics::counter(const std::string& name, const std::string& help) {
  return atomic_entry(name, help, "counter");
}

std::atomic<std::int64_t>& Metrics::gauge(const std::string& name, const std::string& help) {
  return atomic_entry(name, help, "gauge");
}

std::atomic<std::int64_t>& Metrics::atomic_entry(const std::string& name, const std::string& help, const char* type) {
  std::lock_guard lock(mutex_);
  Entry& e = entries_[name];
  if (!e.value) e.value = std::make_unique<std::atomic<std::int64_t>>(0);
  e.help = help;
  e.type = type;
  return *e.value;
}

void Metrics::gauge_fn(const std::string& name, const std::string& help, std::function<double()> value, bool counter) {
  std::lock_guard lock(mutex_);
  Entry& e = entries_[name];
  e.help = help;
  e.type = counter ? "counter" : "gauge";
  e.fn = std::move(value);
}

Histogram& Metrics::histogram(const std::string& name, const std::string& help, std::vector<double> upper_bounds) {
  std::lock_guard lock(mutex_);
  Entry& e = entries_[name];
  if (!e.histogram) e.histogram = std::make_unique<Histogram>(std::move(upper_bounds));
  e.help = help;
  e.type = "histogram";
  return *e.histogram;
}

namespace {
std::string number(double v) {
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  if (std::isnan(v)) return "NaN";
  std::ostringstream o;
  o.precision(17);
  o << v;
  return o.str();
}
}  // namespace

std::string Metrics::render() const {
  std::lock_guard lock(mutex_);
  std::ostringstream o;
  for (const auto& [name, e] : entries_) {
    o << "# HELP " << name << " " << e.help << "\n# TYPE " << name << " " << e.type << "\n";
    if (e.histogram) {
      const auto s = e.histogram->snapshot();
      for (std::size_t i = 0; i < s.bounds.size(); ++i)
        o << name << "_bucket{le=\"" << number(s.bounds[i]) << "\"} " << s.cumulative[i] << "\n";
      o << name << "_bucket{le=\"+Inf\"} " << s.cumulative.back() << "\n";
      o << name << "_sum " << number(s.sum) << "\n" << name << "_count " << s.count << "\n";
    } else if (e.fn) {
      o << name << " " << number(e.fn()) << "\n";
    } else if (e.value) {
      o << name << " " << e.value->load(std::memory_order_relaxed) << "\n";
    }
  }
  return o.str();
}

std::vector<double> latency_buckets_s() {
  return {50e-6, 100e-6, 250e-6, 500e-6, 1e-3, 2.5e-3, 5e-3, 10e-3, 25e-3, 50e-3, 100e-3, 250e-3, 500e-3, 1.0, 2.5, 5.0};
}

std::vector<double> log_buckets(double lo, double hi, int per_decade) {
  if (!(lo > 0) || !(hi > lo) || per_decade < 1) throw InvalidArgument("log_buckets", "bad range", "0 < lo < hi, per_decade >= 1");
  std::vector<double> out;
  const double step = std::pow(10.0, 1.0 / per_decade);
  for (double b = lo; b <= hi * (1 + 1e-9); b *= step) out.push_back(b);
  return out;
}

}  // namespace reach::service
