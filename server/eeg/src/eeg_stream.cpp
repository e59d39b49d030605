#include "reach/eeg/eeg_stream.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <set>

#include <nlohmann/json.hpp>

#include "reach/core/errors.hpp"

namespace reach::eeg::stream {
namespace {

Status fail(std::string code, std::string message) { return Status{"stream." + code, std::move(message)}; }

std::uint16_t le16(const std::byte* p) {
  return static_cast<std::uint16_t>(std::to_integer<unsigned>(p[0]) | (std::to_integer<unsigned>(p[1]) << 8));
}
std::uint32_t le32(const std::byte* p) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | std::to_integer<std::uint32_t>(p[i]);
  return v;
}
std::uint64_t le64(const std::byte* p) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | std::to_integer<std::uint64_t>(p[i]);
  return v;
}
void put(std::vector<std::byte>& out, std::uint64_t v, int n_bytes) {
  for (int i = 0; i < n_bytes; ++i) out.push_back(static_cast<std::byte>((v >> (8 * i)) & 0xFFu));
}

// Deepest bracket nesting outside strings; stops counting past `cap`.
int nesting_depth(std::string_view s, int cap) {
  int depth = 0, deepest = 0;
  bool in_string = false, escaped = false;
  for (char c : s) {
    if (in_string) {
      if (escaped) escaped = false;
      else if (c == '\\') escaped = true;
      else if (c == '"') in_string = false;
      continue;
    }
    if (c == '"') in_string = true;
    else if (c == '[' || c == '{') deepest = std::max(deepest, ++depth);
    else if (c == ']' || c == '}') --depth;
    if (deepest > cap) break;
  }
  return deepest;
}

}  // namespace

Parsed<Hello> parse_hello(std::string_view json, const Limits& limits) {
  Parsed<Hello> out;
  if (json.size() > limits.max_hello_bytes) {
    out.status = fail("too_large", "hello of " + std::to_string(json.size()) + " bytes (at most " +
                                       std::to_string(limits.max_hello_bytes) + ")");
    return out;
  }
  if (nesting_depth(json, 4) > 3) {
    out.status = fail("bad_hello", "hello nests deeper than 3 levels (an object with one array)");
    return out;
  }
  const nlohmann::json j = nlohmann::json::parse(json.begin(), json.end(), nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    out.status = fail("bad_hello", "hello is not a JSON object");
    return out;
  }
  const auto type = j.find("type");
  if (type == j.end() || !type->is_string() || type->get<std::string>() != "eeg.hello") {
    out.status = fail("bad_hello", "hello.type must be \"eeg.hello\"");
    return out;
  }
  const auto id = j.find("stream_id");
  if (id == j.end() || !id->is_number_unsigned() || id->get<std::uint64_t>() > 0xFFFFFFFFull) {
    out.status = fail("bad_hello", "hello.stream_id must be an integer in [0, 4294967295]");
    return out;
  }
  out.value.stream_id = static_cast<std::uint32_t>(id->get<std::uint64_t>());
  const auto rate = j.find("srate_hz");
  if (rate == j.end() || !rate->is_number()) {
    out.status = fail("bad_hello", "hello.srate_hz must be a number");
    return out;
  }
  const double fs = rate->get<double>();
  if (!(fs >= limits.min_srate_hz && fs <= limits.max_srate_hz)) {
    out.status = fail("bad_hello", "hello.srate_hz = " + reach::detail::to_text(fs) + " is not in [" +
                                       reach::detail::to_text(limits.min_srate_hz) + ", " +
                                       reach::detail::to_text(limits.max_srate_hz) + "]");
    return out;
  }
  out.value.srate_hz = fs;
  const auto names = j.find("channel_names");
  if (names == j.end() || !names->is_array() || names->empty() ||
      names->size() > static_cast<std::size_t>(limits.max_channels)) {
    out.status = fail("bad_hello", "hello.channel_names must be an array of 1.." +
                                       std::to_string(limits.max_channels) + " names");
    return out;
  }
  std::set<std::string> seen;
  for (const auto& n : *names) {
    if (!n.is_string() || n.get<std::string>().empty() || n.get<std::string>().size() > 64) {
      out.status = fail("bad_hello", "hello.channel_names must hold non-empty strings of at most 64 bytes");
      return out;
    }
    if (!seen.insert(n.get<std::string>()).second) {
      out.status = fail("bad_hello", "hello.channel_names repeats \"" + n.get<std::string>() + "\"");
      return out;
    }
    out.value.channel_names.push_back(n.get<std::string>());
  }
  if (const auto u = j.find("units"); u != j.end()) {
    if (!u->is_string() || u->get<std::string>() != "uV") {
      out.status = fail("bad_hello", "hello.units must be \"uV\" (samples in microvolts)");
      return out;
    }
  }
  return out;
}

Parsed<Frame> parse_frame(std::span<const std::byte> bytes, const Limits& limits) {
  Parsed<Frame> out;
  if (bytes.size() < kHeaderBytes) {
    out.status = fail("truncated", "frame of " + std::to_string(bytes.size()) + " bytes is shorter than its " +
                                       std::to_string(kHeaderBytes) + "-byte header");
    return out;
  }
  const std::byte* p = bytes.data();
  if (le32(p) != kMagic) {
    out.status = fail("bad_magic", "frame does not start with \"RSE1\" (not an EEG frame)");
    return out;
  }
  if (const auto v = le16(p + 4); v != kVersion) {
    out.status = fail("bad_version", "frame version = " + std::to_string(v) + " (this server reads 1)");
    return out;
  }
  if (const auto h = le16(p + 6); h != kHeaderBytes) {
    out.status = fail("bad_header", "header_bytes = " + std::to_string(h) + " (version 1 has 24)");
    return out;
  }
  Frame& f = out.value;
  f.stream_id = le32(p + 8);
  const std::uint64_t first = le64(p + 12);
  f.n_channels = le16(p + 20);
  f.n_samples = le16(p + 22);
  if (first > (std::uint64_t{1} << 62)) {
    out.status = fail("bad_header", "first_sample = " + std::to_string(first) + " (at most 2^62)");
    return out;
  }
  f.first_sample = static_cast<std::int64_t>(first);
  if (f.n_channels < 1 || f.n_channels > limits.max_channels) {
    out.status = fail("bad_header", "n_channels = " + std::to_string(f.n_channels) + " (allowed 1.." +
                                        std::to_string(limits.max_channels) + ")");
    return out;
  }
  if (f.n_samples < 1 || f.n_samples > limits.max_samples_per_frame) {
    out.status = fail("bad_header", "n_samples = " + std::to_string(f.n_samples) + " (allowed 1.." +
                                        std::to_string(limits.max_samples_per_frame) + ")");
    return out;
  }
  const std::size_t n_values = static_cast<std::size_t>(f.n_channels) * static_cast<std::size_t>(f.n_samples);
  const std::size_t want = kHeaderBytes + 4 * n_values;
  if (bytes.size() != want) {
    out.status = fail(bytes.size() < want ? "truncated" : "size_mismatch",
                      "frame of " + std::to_string(bytes.size()) + " bytes, its header announces " +
                          std::to_string(f.n_channels) + " channels × " + std::to_string(f.n_samples) +
                          " samples = " + std::to_string(want) + " bytes");
    return out;
  }
  f.samples.resize(n_values);
  for (std::size_t i = 0; i < n_values; ++i) {
    const float v = std::bit_cast<float>(le32(p + kHeaderBytes + 4 * i));
    if (!std::isfinite(v)) {
      out.status = fail("non_finite", "sample " + std::to_string(i / static_cast<std::size_t>(f.n_channels)) +
                                          " of channel " + std::to_string(i % static_cast<std::size_t>(f.n_channels)) +
                                          " is not finite");
      f.samples.clear();
      return out;
    }
    f.samples[i] = v;
  }
  return out;
}

Status check_frame(const Hello& hello, const Frame& frame) {
  if (frame.stream_id != hello.stream_id)
    return fail("unknown_stream", "frame for stream_id " + std::to_string(frame.stream_id) +
                                      ", the hello announced " + std::to_string(hello.stream_id));
  if (static_cast<std::size_t>(frame.n_channels) != hello.channel_names.size())
    return fail("channel_count", "frame has " + std::to_string(frame.n_channels) + " channels, the hello announced " +
                                     std::to_string(hello.channel_names.size()));
  return {};
}

Status check_rehello(const Hello& current, const Hello& next) {
  if (next.srate_hz != current.srate_hz)
    return fail("rate_change", "srate_hz changed mid-stream from " + reach::detail::to_text(current.srate_hz) + " to " +
                                   reach::detail::to_text(next.srate_hz) + " Hz");
  if (next.channel_names != current.channel_names)
    return fail("channel_change", "channel_names changed mid-stream");
  if (next.stream_id != current.stream_id)
    return fail("unknown_stream", "stream_id changed mid-stream from " + std::to_string(current.stream_id) +
                                      " to " + std::to_string(next.stream_id));
  return {};
}

namespace {
void require_consistent(const Frame& f) {
  reach::require(f.n_channels >= 1 && f.n_channels <= 0xFFFF && f.n_samples >= 1 && f.n_samples <= 0xFFFF &&
                     f.samples.size() == static_cast<std::size_t>(f.n_channels) * static_cast<std::size_t>(f.n_samples),
                 "frame", std::to_string(f.n_channels) + " channels × " + std::to_string(f.n_samples) +
                              " samples with " + std::to_string(f.samples.size()) + " values",
                 "1..65535 channels and samples, n_channels × n_samples values");
  reach::require(f.first_sample >= 0, "frame.first_sample", std::to_string(f.first_sample), ">= 0");
}
}  // namespace

std::vector<std::byte> encode_frame(const Frame& f) {
  require_consistent(f);
  std::vector<std::byte> out;
  out.reserve(kHeaderBytes + 4 * f.samples.size());
  put(out, kMagic, 4);
  put(out, kVersion, 2);
  put(out, kHeaderBytes, 2);
  put(out, f.stream_id, 4);
  put(out, static_cast<std::uint64_t>(f.first_sample), 8);
  put(out, static_cast<std::uint64_t>(f.n_channels), 2);
  put(out, static_cast<std::uint64_t>(f.n_samples), 2);
  for (float v : f.samples) put(out, std::bit_cast<std::uint32_t>(v), 4);
  return out;
}

std::string encode_hello(const Hello& h) {
  nlohmann::json j = {{"type", "eeg.hello"},
                      {"stream_id", h.stream_id},
                      {"srate_hz", h.srate_hz},
                      {"channel_names", h.channel_names},
                      {"units", h.units}};
  return j.dump();
}

Chunk to_chunk(const Frame& f, double timestamp_s) {
  require_consistent(f);
  Chunk c;
  c.first_sample = f.first_sample;
  c.timestamp_s = timestamp_s;
  c.data.resize(f.n_channels, f.n_samples);
  // interleaved sample-major = column-major (n_channels, n_samples)
  std::memcpy(c.data.data(), f.samples.data(), sizeof(float) * f.samples.size());
  return c;
}

}  // namespace reach::eeg::stream
