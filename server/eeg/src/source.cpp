#include "reach/eeg/source.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <thread>

#include "reach/core/errors.hpp"

namespace reach::eeg {

// ---- clocks ----------------------------------------------------------------------------------
SteadyClock::SteadyClock() : start_(std::chrono::steady_clock::now()) {}

double SteadyClock::now_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void SteadyClock::sleep_until(double t_s) {
  const auto target = start_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                   std::chrono::duration<double>(t_s));
  std::this_thread::sleep_until(target);
}

SimulatedClock::SimulatedClock(double start_s) : now_(start_s) {
  require(std::isfinite(start_s), "start_s", detail::to_text(start_s), "a finite time");
}

void SimulatedClock::sleep_until(double t_s) {
  double cur = now_.load(std::memory_order_acquire);
  while (t_s > cur && !now_.compare_exchange_weak(cur, t_s, std::memory_order_acq_rel)) {
  }
}

void SimulatedClock::advance(double dt_s) {
  require(dt_s >= 0.0 && std::isfinite(dt_s), "dt_s", detail::to_text(dt_s), ">= 0 and finite");
  now_.fetch_add(dt_s, std::memory_order_acq_rel);
}

// ---- issues ----------------------------------------------------------------------------------
const char* to_string(StreamIssueKind kind) {
  switch (kind) {
    case StreamIssueKind::overflow: return "overflow";
    case StreamIssueKind::gap: return "gap";
    case StreamIssueKind::rewind: return "rewind";
    case StreamIssueKind::stall: return "stall";
    case StreamIssueKind::resumed: return "resumed";
    case StreamIssueKind::lagging: return "lagging";
    case StreamIssueKind::ended: return "ended";
  }
  return "unknown";
}

// ---- ring ------------------------------------------------------------------------------------
ChunkRing::ChunkRing(std::int64_t capacity_samples) : capacity_(capacity_samples) {
  require_positive("capacity_samples", capacity_samples);
}

void ChunkRing::push(Chunk chunk, double now_s) {
  if (chunk.n_samples() == 0) return;
  std::lock_guard lock(mutex_);
  std::int64_t dropped = 0;
  std::int64_t first_dropped = -1;
  if (chunk.n_samples() > capacity_) {
    // Keep the newest samples of an oversized chunk; its head is lost like an old chunk.
    const std::int64_t cut = chunk.n_samples() - capacity_;
    first_dropped = chunk.first_sample;
    dropped += cut;
    Eigen::MatrixXf tail = chunk.data.rightCols(capacity_);
    chunk.data = std::move(tail);
    chunk.first_sample += cut;
    std::erase_if(chunk.events, [&](const Event& e) { return e.sample < chunk.first_sample; });
  }
  while (size_ + chunk.n_samples() > capacity_ && !chunks_.empty()) {
    const Chunk& old = chunks_.front();
    if (first_dropped < 0 || old.first_sample < first_dropped) first_dropped = old.first_sample;
    dropped += old.n_samples();
    size_ -= old.n_samples();
    chunks_.pop_front();
  }
  if (dropped > 0) {
    dropped_total_ += dropped;
    StreamIssue s;
    s.kind = StreamIssueKind::overflow;
    s.at_s = now_s;
    s.got_sample = first_dropped;
    s.n_samples = dropped;
    std::ostringstream os;
    os << "ring buffer full (capacity " << capacity_ << " samples): dropped " << dropped
       << " samples from sample " << first_dropped;
    s.message = os.str();
    issues_.push_back(std::move(s));
  }
  size_ += chunk.n_samples();
  chunks_.push_back(std::move(chunk));
}

std::optional<Chunk> ChunkRing::pop() {
  std::lock_guard lock(mutex_);
  if (chunks_.empty()) return std::nullopt;
  Chunk c = std::move(chunks_.front());
  chunks_.pop_front();
  size_ -= c.n_samples();
  return c;
}

std::vector<StreamIssue> ChunkRing::take_issues() {
  std::lock_guard lock(mutex_);
  std::vector<StreamIssue> out;
  out.swap(issues_);
  return out;
}

std::int64_t ChunkRing::size_samples() const {
  std::lock_guard lock(mutex_);
  return size_;
}
std::int64_t ChunkRing::free_samples() const {
  std::lock_guard lock(mutex_);
  return capacity_ - size_;
}
std::int64_t ChunkRing::dropped_samples_total() const {
  std::lock_guard lock(mutex_);
  return dropped_total_;
}

// ---- reader ----------------------------------------------------------------------------------
std::int64_t Pulled::n_samples() const {
  std::int64_t n = 0;
  for (const auto& c : chunks) n += c.n_samples();
  return n;
}

SourceReader::SourceReader(Source& source, const Clock& clock, ReaderLimits limits)
    : source_(source), clock_(clock), limits_(limits), ring_(limits.ring_capacity_samples),
      last_data_s_(clock.now_s()) {
  require_positive("max_chunk_samples", limits.max_chunk_samples);
  require_positive("stall_limit_s", limits.stall_limit_s);
  require_positive("lag_limit_s", limits.lag_limit_s);
}

std::int64_t SourceReader::pump() {
  std::int64_t moved = 0;
  for (;;) {
    const std::int64_t room = std::min(ring_.free_samples(), limits_.max_chunk_samples);
    if (room <= 0) break;
    std::optional<Chunk> c = source_.read(room);
    if (!c) break;
    const auto& info = source_.info();
    if (c->data.rows() != static_cast<Eigen::Index>(info.channel_names.size()))
      throw DataError("bad_shape", "source " + info.name + " delivered a chunk of " +
                                       std::to_string(c->data.rows()) + " channels, expected " +
                                       std::to_string(info.channel_names.size()));
    moved += c->n_samples();
    ring_.push(std::move(*c), clock_.now_s());
  }
  return moved;
}

void SourceReader::issue(Pulled& out, StreamIssue s) const {
  s.message = source_.info().name + ": " + s.message;
  out.issues.push_back(std::move(s));
}

namespace {

// A chunk that does not start at the expected sample: a gap (samples lost) or a rewind.
StreamIssue discontinuity(const Chunk& c, std::int64_t expected, double now) {
  StreamIssue s;
  s.at_s = now;
  s.expected_sample = expected;
  s.got_sample = c.first_sample;
  std::ostringstream os;
  if (c.first_sample > expected) {
    s.kind = StreamIssueKind::gap;
    s.n_samples = c.first_sample - expected;
    os << "gap of " << s.n_samples << " samples: expected sample " << expected << ", got "
       << c.first_sample;
  } else {
    s.kind = StreamIssueKind::rewind;
    s.n_samples = expected - c.first_sample;
    os << "sample index went back by " << s.n_samples << ": expected sample " << expected
       << ", got " << c.first_sample;
  }
  s.message = os.str();
  return s;
}

}  // namespace

Pulled SourceReader::pull() {
  Pulled out;
  const double now = clock_.now_s();
  for (auto& s : ring_.take_issues()) {
    s.expected_sample = expected_;
    issue(out, std::move(s));
  }
  double newest_ts = -1.0;
  while (auto c = ring_.pop()) {
    if (expected_ >= 0 && c->first_sample != expected_) issue(out, discontinuity(*c, expected_, now));
    expected_ = std::max(expected_, c->end_sample());
    newest_ts = std::max(newest_ts, c->timestamp_s);
    out.chunks.push_back(std::move(*c));
  }

  if (!out.chunks.empty()) {
    if (stalled_) {
      StreamIssue s;
      s.kind = StreamIssueKind::resumed;
      s.at_s = now;
      s.silent_s = now - last_data_s_;
      s.message = "data resumed after " + detail::to_text(s.silent_s) + " s without data";
      issue(out, std::move(s));
      stalled_ = false;
    }
    last_data_s_ = now;
    const double lag = now - newest_ts;
    if (lag > limits_.lag_limit_s && !lagging_) {
      StreamIssue s;
      s.kind = StreamIssueKind::lagging;
      s.at_s = now;
      s.lag_s = lag;
      s.message = "newest data is " + detail::to_text(lag) + " s old (limit " +
                  detail::to_text(limits_.lag_limit_s) + " s): the source falls behind";
      issue(out, std::move(s));
      lagging_ = true;
    } else if (lag <= limits_.lag_limit_s) {
      lagging_ = false;
    }
  } else if (source_.finished()) {
    if (!ended_) {
      StreamIssue s;
      s.kind = StreamIssueKind::ended;
      s.at_s = now;
      s.expected_sample = expected_;
      s.message = "source ended after sample " + std::to_string(expected_);
      issue(out, std::move(s));
      ended_ = true;
    }
  } else if (!stalled_ && now - last_data_s_ > limits_.stall_limit_s) {
    StreamIssue s;
    s.kind = StreamIssueKind::stall;
    s.at_s = now;
    s.silent_s = now - last_data_s_;
    s.expected_sample = expected_;
    s.message = "no data for " + detail::to_text(s.silent_s) + " s (limit " +
                detail::to_text(limits_.stall_limit_s) + " s), waiting for sample " +
                std::to_string(expected_);
    issue(out, std::move(s));
    stalled_ = true;
  }
  return out;
}

}  // namespace reach::eeg
