#pragma once
// The live EEG input of the server (proto/eeg-stream.md): one bridge at a time connects to the
// WebSocket /ws/eeg, sends its hello and binary frames; they land in a bounded ring stamped on
// the hub's clock. A session or calibration with source kind "stream" takes the stream for
// itself (one user at a time) through the Source that lease() returns, on the same clock.
#include <atomic>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "reach/eeg/network_input.hpp"
#include "reach/eeg/source.hpp"

namespace reach::service {

class StreamHub {
public:
  explicit StreamHub(double ring_seconds = 30.0);

  // The bridge's connection. connect() refuses a second one (false).
  bool connect(std::uint64_t connection_id);
  void disconnect(std::uint64_t connection_id);
  // Returns the stream status of the message (ok, or the code of proto/eeg-stream.md §3).
  eeg::stream::Status on_text(std::uint64_t connection_id, const std::string& json);
  eeg::stream::Status on_binary(std::uint64_t connection_id, const std::string& bytes);

  bool has_hello() const;
  eeg::SourceInfo info() const;  // valid once has_hello()
  std::shared_ptr<eeg::Clock> clock() const { return clock_; }

  // Takes the stream for one user: nullopt when there is no stream (no hello yet) or another
  // user holds it. The Source pops the ring (its chunks cut to max_samples); releasing it (its
  // destruction) gives the stream back. Data that arrived before the lease is discarded.
  std::unique_ptr<eeg::Source> lease(std::string* why_not);

private:
  class Leased;
  std::shared_ptr<eeg::SteadyClock> clock_;
  mutable std::mutex mutex_;
  std::unique_ptr<eeg::NetworkInput> input_;  // recreated for each new bridge connection
  std::shared_ptr<eeg::ChunkRing> ring_;
  std::optional<std::uint64_t> connection_;
  std::atomic<bool> leased_{false};
  std::int64_t ring_capacity_samples_ = 0;
  double ring_seconds_;
};

}  // namespace reach::service
