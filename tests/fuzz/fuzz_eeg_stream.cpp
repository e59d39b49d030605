// The live EEG wire format (proto/eeg-stream.md). The first byte picks the parser: even → the
// JSON hello, odd → a binary frame. Both promise never to throw on wire input. A frame that
// parses must survive encode → parse unchanged (bit for bit) and become a chunk.
#include <cassert>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string_view>

#include "reach/eeg/eeg_stream.hpp"

namespace st = reach::eeg::stream;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const bool hello = (data[0] & 1) == 0;
  const auto* rest = data + 1;
  const std::size_t n = size - 1;
  if (hello) {
    const auto h = st::parse_hello(std::string_view(reinterpret_cast<const char*>(rest), n));
    if (h.ok()) {
      const auto again = st::parse_hello(st::encode_hello(h.value));
      if (!again.ok() || again.value.channel_names != h.value.channel_names || again.value.srate_hz != h.value.srate_hz)
        __builtin_trap();
      if (!st::check_rehello(h.value, again.value).ok()) __builtin_trap();
    }
    return 0;
  }
  const auto f = st::parse_frame(std::span(reinterpret_cast<const std::byte*>(rest), n));
  if (!f.ok()) return 0;
  const auto bytes = st::encode_frame(f.value);
  const auto g = st::parse_frame(bytes);
  if (!g.ok() || g.value.n_channels != f.value.n_channels || g.value.n_samples != f.value.n_samples ||
      g.value.first_sample != f.value.first_sample || g.value.samples.size() != f.value.samples.size() ||
      std::memcmp(g.value.samples.data(), f.value.samples.data(), f.value.samples.size() * sizeof(float)) != 0)
    __builtin_trap();
  st::Hello h;
  h.stream_id = f.value.stream_id;
  h.srate_hz = 512;
  for (int c = 0; c < f.value.n_channels; ++c) h.channel_names.push_back("C" + std::to_string(c));
  if (!st::check_frame(h, f.value).ok()) __builtin_trap();
  const auto chunk = st::to_chunk(f.value, 0.0);
  (void)chunk;
  return 0;
}
