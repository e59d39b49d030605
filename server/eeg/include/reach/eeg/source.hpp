#pragma once
// One interface for every EEG source (virtual subject, file replay, network, amplifier), the
// clock injected into them, and the bounded ring buffer through which the session loop pulls
// them. Trouble in the stream (overflow, gaps, stalls, lag) is reported as typed issues, never
// hidden. How to add a source: server/eeg/SOURCES.md.
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "reach/eeg/recording.hpp"

namespace reach::eeg {

// ---------------------------------------------------------------------------------------------
// Time. Sources and the loop read time only through a Clock, so the same code runs in real
// time (SteadyClock) and as fast as the CPU allows (SimulatedClock, advanced by the loop).
// ---------------------------------------------------------------------------------------------
class Clock {
public:
  virtual ~Clock() = default;
  virtual double now_s() const = 0;            // monotonic, seconds
  virtual void sleep_until(double t_s) = 0;    // returns when now_s() >= t_s
};

// Real time: std::chrono::steady_clock, 0 at construction.
class SteadyClock final : public Clock {
public:
  SteadyClock();
  double now_s() const override;
  void sleep_until(double t_s) override;

private:
  std::chrono::steady_clock::time_point start_;
};

// Simulated time: stands still until advanced; sleep_until jumps to the requested time at
// once. Thread-safe (one writer advancing, any number of readers).
class SimulatedClock final : public Clock {
public:
  explicit SimulatedClock(double start_s = 0.0);
  double now_s() const override { return now_.load(std::memory_order_acquire); }
  void sleep_until(double t_s) override;  // never moves time backwards
  void advance(double dt_s);              // dt_s >= 0

private:
  std::atomic<double> now_;
};

// ---------------------------------------------------------------------------------------------
// Data.
// ---------------------------------------------------------------------------------------------
struct SourceInfo {
  std::string name;                        // e.g. "virtual-subject", "replay:<file>"
  double srate_hz = 0.0;
  std::vector<std::string> channel_names;  // n_channels, in row order of Chunk::data
  std::string units = "uV";
};

struct Chunk {
  std::int64_t first_sample = 0;  // stream index of column 0 (0-based, increases by n_samples)
  double timestamp_s = 0.0;       // clock time at which the last sample was acquired
  Eigen::MatrixXf data;           // (n_channels, n_samples)
  std::vector<Event> events;      // markers whose Event::sample (stream index) lies in the chunk

  std::int64_t n_samples() const { return data.cols(); }
  std::int64_t end_sample() const { return first_sample + data.cols(); }
};

class Source {
public:
  virtual ~Source() = default;
  virtual const SourceInfo& info() const = 0;
  // The next chunk that is due by the source's clock, with at most max_samples samples
  // (max_samples >= 1); nullopt when nothing is due yet or the source has ended. Never blocks.
  virtual std::optional<Chunk> read(std::int64_t max_samples) = 0;
  // True once the source will deliver nothing more (a replay without looping at its end).
  virtual bool finished() const = 0;
};

// ---------------------------------------------------------------------------------------------
// Stream issues, the typed events of a troubled stream.
// ---------------------------------------------------------------------------------------------
enum class StreamIssueKind {
  overflow,  // the ring was full: the oldest chunks were dropped (n_samples of them)
  gap,       // a chunk started after the expected sample: n_samples missing
  rewind,    // a chunk started before the expected sample (repeated or out-of-order data)
  stall,     // no data for longer than the stall limit (silent_s so far)
  resumed,   // data again after a stall (silent_s in total)
  lagging,   // data arrived later than the lag limit after it was acquired (lag_s)
  ended,     // the source finished and everything it delivered has been pulled
};
const char* to_string(StreamIssueKind kind);

struct StreamIssue {
  StreamIssueKind kind = StreamIssueKind::gap;
  double at_s = 0.0;                   // clock time of detection
  std::int64_t expected_sample = 0;    // gap, rewind, overflow: next sample the reader expected
  std::int64_t got_sample = 0;         // gap, rewind: first sample of the chunk; overflow: first dropped
  std::int64_t n_samples = 0;          // gap: missing; rewind: repeated; overflow: dropped
  double silent_s = 0.0;               // stall, resumed
  double lag_s = 0.0;                  // lagging
  std::string message;                 // one line naming the source and the numbers
};

// ---------------------------------------------------------------------------------------------
// A bounded FIFO of chunks, capacity in samples. Thread-safe: an acquisition thread pushes,
// the session loop pops. When a push does not fit, the oldest chunks are dropped and an
// overflow is recorded (memory stays bounded; the loss is reported, not hidden).
// ---------------------------------------------------------------------------------------------
class ChunkRing {
public:
  explicit ChunkRing(std::int64_t capacity_samples);  // capacity_samples >= 1

  // A chunk larger than the capacity keeps only its newest capacity_samples samples.
  void push(Chunk chunk, double now_s);
  std::optional<Chunk> pop();
  std::vector<StreamIssue> take_issues();  // overflow issues recorded since the last call

  std::int64_t capacity_samples() const { return capacity_; }
  std::int64_t size_samples() const;
  std::int64_t free_samples() const;
  std::int64_t dropped_samples_total() const;

private:
  mutable std::mutex mutex_;
  std::int64_t capacity_;
  std::int64_t size_ = 0;
  std::int64_t dropped_total_ = 0;
  std::deque<Chunk> chunks_;
  std::vector<StreamIssue> issues_;
};

struct ReaderLimits {
  std::int64_t ring_capacity_samples = 8192;  // 16 s at 512 Hz
  std::int64_t max_chunk_samples = 512;       // largest chunk asked of the source at once
  double stall_limit_s = 1.0;                 // no data for longer → stall
  double lag_limit_s = 1.0;                   // chunk older than this when pulled → lagging
};

// What the session loop gets from one pull: the chunks in order, and the issues found.
struct Pulled {
  std::vector<Chunk> chunks;
  std::vector<StreamIssue> issues;
  std::int64_t n_samples() const;
};

// The session loop's side of a source: pump() moves what the source has due into the ring
// (from the loop or from an acquisition thread), pull() takes it out and checks continuity,
// stalls and lag. For push sources (a network peer), feed ring() directly instead of pump().
class SourceReader {
public:
  SourceReader(Source& source, const Clock& clock, ReaderLimits limits = {});

  // Reads due chunks until the source has none or the ring is full (a pull source is never
  // read past the ring's free space, so it loses nothing: it falls behind, reported as lag).
  // Returns the number of samples moved.
  std::int64_t pump();
  Pulled pull();  // everything in the ring, plus the issues

  ChunkRing& ring() { return ring_; }
  const SourceInfo& info() const { return source_.info(); }
  // Stream index the next chunk should start at (the first chunk sets it; -1 before).
  std::int64_t next_expected_sample() const { return expected_; }

private:
  void issue(Pulled& out, StreamIssue s) const;

  Source& source_;
  const Clock& clock_;
  ReaderLimits limits_;
  ChunkRing ring_;
  std::int64_t expected_ = -1;
  double last_data_s_;
  bool stalled_ = false;
  bool lagging_ = false;
  bool ended_ = false;
};

}  // namespace reach::eeg
