#include "reach/eeg/network_input.hpp"

namespace reach::eeg {

NetworkInput::NetworkInput(stream::Limits limits) : limits_(limits) { info_.name = "network"; }

stream::Status NetworkInput::on_text(std::string_view json) {
  auto parsed = stream::parse_hello(json, limits_);
  if (!parsed.ok()) {
    rejected_.fetch_add(1, std::memory_order_relaxed);
    return parsed.status;
  }
  if (has_hello()) {
    stream::Status s = stream::check_rehello(hello_, parsed.value);
    if (!s.ok()) rejected_.fetch_add(1, std::memory_order_relaxed);
    return s;
  }
  hello_ = std::move(parsed.value);
  info_.name = "network:" + std::to_string(hello_.stream_id);
  info_.srate_hz = hello_.srate_hz;
  info_.channel_names = hello_.channel_names;
  info_.units = hello_.units;
  has_hello_.store(true, std::memory_order_release);
  return {};
}

stream::Status NetworkInput::on_binary(std::span<const std::byte> bytes, double now_s, ChunkRing& ring) {
  if (!has_hello()) {
    rejected_.fetch_add(1, std::memory_order_relaxed);
    return {"stream.no_hello", "a binary frame arrived before the eeg.hello message"};
  }
  auto parsed = stream::parse_frame(bytes, limits_);
  stream::Status s = parsed.ok() ? stream::check_frame(hello_, parsed.value) : parsed.status;
  if (!s.ok()) {
    rejected_.fetch_add(1, std::memory_order_relaxed);
    return s;
  }
  ring.push(stream::to_chunk(parsed.value, now_s), now_s);
  accepted_.fetch_add(1, std::memory_order_relaxed);
  return {};
}

}  // namespace reach::eeg
