#pragma once
// The live network input's wire format (proto/eeg-stream.md): a JSON hello, then binary frames
// of a 24-byte little-endian header and interleaved float32 samples. Pure, bounded functions
// that never throw on bad input (every outcome is a value), so a fuzzer can drive them; the
// WebSocket session turns their errors into messages on the socket.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "reach/eeg/source.hpp"

namespace reach::eeg::stream {

inline constexpr std::uint32_t kMagic = 0x31455352;  // bytes "RSE1"
inline constexpr std::uint16_t kVersion = 1;
inline constexpr std::size_t kHeaderBytes = 24;

struct Limits {
  int max_channels = 256;
  int max_samples_per_frame = 4096;
  std::size_t max_hello_bytes = 64 * 1024;
  double min_srate_hz = 1.0;
  double max_srate_hz = 100000.0;
};

struct Hello {
  std::uint32_t stream_id = 0;
  double srate_hz = 0.0;
  std::vector<std::string> channel_names;  // n_channels, unique, non-empty
  std::string units = "uV";
};

struct Frame {
  std::uint32_t stream_id = 0;
  std::int64_t first_sample = 0;
  int n_channels = 0;
  int n_samples = 0;
  std::vector<float> samples;  // n_samples × n_channels, interleaved (sample-major)
};

// code: stable "stream.<reason>" (see proto/eeg-stream.md); message names the field, the value
// and what is allowed. ok() when code is empty.
struct Status {
  std::string code;
  std::string message;
  bool ok() const { return code.empty(); }
};

template <class T> struct Parsed {
  T value;
  Status status;
  bool ok() const { return status.ok(); }
};

// {"type": "eeg.hello", "stream_id": 1, "srate_hz": 512, "channel_names": [...], "units": "uV"}
Parsed<Hello> parse_hello(std::string_view json, const Limits& limits = {});
Parsed<Frame> parse_frame(std::span<const std::byte> bytes, const Limits& limits = {});

// A frame against the stream's hello: same stream id and channel count.
Status check_frame(const Hello& hello, const Frame& frame);
// A second hello on the same connection: the sampling rate and channels may not change.
Status check_rehello(const Hello& current, const Hello& next);

// For bridges and tests: the exact bytes of a frame / the JSON of a hello. encode_frame and
// to_chunk throw InvalidArgument "frame" for a frame whose sizes disagree (a caller's bug,
// not wire input).
std::vector<std::byte> encode_frame(const Frame& frame);
std::string encode_hello(const Hello& hello);

// A checked frame as a source chunk: data (n_channels, n_samples), timestamp as given.
Chunk to_chunk(const Frame& frame, double timestamp_s);

}  // namespace reach::eeg::stream
