#pragma once
// The live network input as a push source: the WebSocket session hands it each
// message; it checks them against proto/eeg-stream.md and the stream's hello and pushes good
// frames into the reader's bounded ring. Every rejection is a stream::Status for the socket;
// nothing here closes the connection or throws on wire input.
#include <atomic>
#include <cstdint>
#include <span>
#include <string_view>

#include "reach/eeg/eeg_stream.hpp"
#include "reach/eeg/source.hpp"

namespace reach::eeg {

class NetworkInput final : public Source {
public:
  explicit NetworkInput(stream::Limits limits = {});

  // A text message: the hello. The first fixes info(); a later one must repeat it
  // (stream.rate_change / stream.channel_change / stream.unknown_stream otherwise).
  stream::Status on_text(std::string_view json);
  // A binary message: parsed, checked against the hello (stream.no_hello before one), then
  // pushed into `ring` stamped now_s. A full ring drops its oldest data and records an
  // overflow, so a flooding peer costs bounded memory and is reported by the reader.
  stream::Status on_binary(std::span<const std::byte> bytes, double now_s, ChunkRing& ring);
  void close() { closed_.store(true, std::memory_order_release); }  // the peer is gone

  // Call on_text/on_binary from one thread (the connection's strand). info() is valid, and
  // fixed, once has_hello() is true.
  bool has_hello() const { return has_hello_.load(std::memory_order_acquire); }
  const SourceInfo& info() const override { return info_; }
  std::optional<Chunk> read(std::int64_t) override { return std::nullopt; }  // push source
  bool finished() const override { return closed_.load(std::memory_order_acquire); }

  std::int64_t frames_accepted() const { return accepted_.load(std::memory_order_relaxed); }
  std::int64_t frames_rejected() const { return rejected_.load(std::memory_order_relaxed); }

private:
  stream::Limits limits_;
  stream::Hello hello_;
  SourceInfo info_;
  std::atomic<bool> has_hello_{false};
  std::atomic<bool> closed_{false};
  std::atomic<std::int64_t> accepted_{0}, rejected_{0};
};

}  // namespace reach::eeg
