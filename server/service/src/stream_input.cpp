#include "reach/service/stream_input.hpp"

#include <span>

namespace reach::service {

// A lease on the hub's ring: a pull Source over a push stream.
class StreamHub::Leased final : public eeg::Source {
public:
  Leased(StreamHub& hub, eeg::SourceInfo info, std::shared_ptr<eeg::ChunkRing> ring)
      : hub_(hub), info_(std::move(info)), ring_(std::move(ring)) {}
  ~Leased() override { hub_.leased_ = false; }
  const eeg::SourceInfo& info() const override { return info_; }
  std::optional<eeg::Chunk> read(std::int64_t max_samples) override {
    if (!pending_) pending_ = ring_->pop();
    if (!pending_) return std::nullopt;
    if (pending_->n_samples() <= max_samples) {
      auto out = std::move(*pending_);
      pending_.reset();
      return out;
    }
    // Cut the chunk: the first max_samples now, the rest on the next read.
    eeg::Chunk head;
    head.first_sample = pending_->first_sample;
    head.timestamp_s = pending_->timestamp_s;
    head.data = pending_->data.leftCols(max_samples);
    for (const auto& e : pending_->events)
      if (e.sample < head.end_sample()) head.events.push_back(e);
    eeg::Chunk tail;
    tail.first_sample = head.end_sample();
    tail.timestamp_s = pending_->timestamp_s;
    tail.data = pending_->data.rightCols(pending_->n_samples() - max_samples);
    for (const auto& e : pending_->events)
      if (e.sample >= head.end_sample()) tail.events.push_back(e);
    pending_ = std::move(tail);
    return head;
  }
  bool finished() const override { return false; }  // a bridge may reconnect: silence is a stall

private:
  StreamHub& hub_;
  eeg::SourceInfo info_;
  std::shared_ptr<eeg::ChunkRing> ring_;
  std::optional<eeg::Chunk> pending_;
};

StreamHub::StreamHub(double ring_seconds) : clock_(std::make_shared<eeg::SteadyClock>()), ring_seconds_(ring_seconds) {}

bool StreamHub::connect(std::uint64_t id) {
  std::lock_guard lock(mutex_);
  if (connection_) return false;
  connection_ = id;
  // A reconnecting bridge keeps the stream (and a lease on it) if its hello repeats the old one.
  if (!input_) input_ = std::make_unique<eeg::NetworkInput>();
  return true;
}

void StreamHub::disconnect(std::uint64_t id) {
  std::lock_guard lock(mutex_);
  if (connection_ == id) connection_.reset();
}

eeg::stream::Status StreamHub::on_text(std::uint64_t id, const std::string& json) {
  std::lock_guard lock(mutex_);
  if (connection_ != id || !input_) return {"stream.busy", "another bridge is streaming"};
  const bool had = input_->has_hello();
  auto st = input_->on_text(json);
  if (st.ok() && !had) {
    const auto& info = input_->info();
    ring_capacity_samples_ = static_cast<std::int64_t>(ring_seconds_ * info.srate_hz);
    ring_ = std::make_shared<eeg::ChunkRing>(std::max<std::int64_t>(1, ring_capacity_samples_));
  }
  return st;
}

eeg::stream::Status StreamHub::on_binary(std::uint64_t id, const std::string& bytes) {
  std::shared_ptr<eeg::ChunkRing> ring;
  {
    std::lock_guard lock(mutex_);
    if (connection_ != id || !input_) return {"stream.busy", "another bridge is streaming"};
    if (!input_->has_hello()) return {"stream.no_hello", "a frame before the eeg.hello message"};
    ring = ring_;
  }
  const auto* p = reinterpret_cast<const std::byte*>(bytes.data());
  // Without a user the ring still fills (bounded: the oldest data is dropped).
  return input_->on_binary(std::span<const std::byte>(p, bytes.size()), clock_->now_s(), *ring);
}

bool StreamHub::has_hello() const {
  std::lock_guard lock(mutex_);
  return input_ && input_->has_hello();
}

eeg::SourceInfo StreamHub::info() const {
  std::lock_guard lock(mutex_);
  return input_ && input_->has_hello() ? input_->info() : eeg::SourceInfo{};
}

std::unique_ptr<eeg::Source> StreamHub::lease(std::string* why_not) {
  std::lock_guard lock(mutex_);
  if (!input_ || !input_->has_hello()) {
    if (why_not) *why_not = "no EEG bridge has connected to /ws/eeg and sent its hello";
    return nullptr;
  }
  if (leased_.exchange(true)) {
    if (why_not) *why_not = "the EEG stream is in use by another session or calibration";
    return nullptr;
  }
  while (ring_->pop()) {
  }  // what arrived before the lease is old
  return std::make_unique<Leased>(*this, input_->info(), ring_);
}

}  // namespace reach::service
