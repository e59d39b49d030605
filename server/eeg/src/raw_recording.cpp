#include "reach/eeg/raw_recording.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <fstream>

#include "reach/core/errors.hpp"
#include "reach/eeg/json_integer.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace reach::eeg {
namespace {

static_assert(std::endian::native == std::endian::little, "the .f32 layout is little-endian");

json event_json(const Event& e) {
  return {{"sample", e.sample}, {"code", e.code}, {"duration_samples", e.duration_samples}, {"label", e.label}};
}

Event event_from(const json& e, const std::string& file) {
  return {json_integer<std::int64_t>(e.at("sample"), "sample", file), json_integer<int>(e.at("code"), "code", file),
          json_integer<std::int64_t>(e.value("duration_samples", json(0)), "duration_samples", file),
          e.value("label", std::string())};
}

json base_meta(const fs::path& f32, double srate_hz, const std::vector<std::string>& names, const std::string& units,
               std::int64_t n_samples, const std::string& status) {
  return {{"format_version", 1},        {"samples_file", f32.filename().string()}, {"srate_hz", srate_hz},
          {"channel_names", names},     {"units", units},                          {"n_samples", n_samples},
          {"status", status}};
}

void write_json_atomically(const fs::path& path, const json& j) {
  const fs::path tmp = path.string() + ".part";
  {
    std::ofstream out(tmp);
    out << j.dump(1) << "\n";
    out.flush();
    if (!out) throw DataError("write_failed", "cannot write " + tmp.string());
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw DataError("write_failed", "cannot rename " + tmp.string() + " to " + path.string() + ": " + ec.message());
}

// The events of PATH.events.jsonl; a torn last line (a crash while writing it) is skipped.
std::vector<json> read_event_log(const fs::path& path) {
  std::vector<json> out;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) {
    if (line.empty()) continue;
    try {
      out.push_back(json::parse(line));
    } catch (const json::exception&) {
      break;
    }
  }
  return out;
}

}  // namespace

fs::path with_extension(const fs::path& path, const std::string& ext) {
  fs::path p = path;
  if (p.extension() == ".json" || p.extension() == ".f32") p.replace_extension();
  return fs::path(p.string() + ext);
}

void save_raw(const Recording& rec, const fs::path& path, const json& extra) {
  const auto f32 = with_extension(path, ".f32"), meta = with_extension(path, ".json");
  const Eigen::MatrixXf samples = rec.data.cast<float>();  // column-major = sample-major
  {
    std::ofstream out(f32, std::ios::binary);
    out.write(reinterpret_cast<const char*>(samples.data()), static_cast<std::streamsize>(samples.size() * sizeof(float)));
    if (!out) throw DataError("write_failed", "cannot write the samples to " + f32.string());
  }
  json j = base_meta(f32, rec.srate_hz, rec.channel_names, "uV", rec.n_samples(), "complete");
  j["events"] = json::array();
  for (const auto& e : rec.events) j["events"].push_back(event_json(e));
  for (auto it = extra.begin(); it != extra.end(); ++it) j[it.key()] = it.value();
  std::ofstream out(meta);
  out << j.dump(1) << "\n";
  if (!out) throw DataError("write_failed", "cannot write " + meta.string());
}

Recording load_raw(const fs::path& path, json* meta_out) {
  const auto meta = with_extension(path, ".json");
  std::ifstream in(meta);
  if (!in) throw DataError("not_found", "recording " + meta.string() + " not found");
  Recording rec;
  try {
    const json j = json::parse(in);
    if (json_integer<int>(j.at("format_version"), "format_version", meta.string()) != 1)
      throw DataError("parse", meta.string() + ": format_version " + j.at("format_version").dump() + ", expected 1");
    rec.srate_hz = j.at("srate_hz").get<double>();
    rec.channel_names = j.at("channel_names").get<std::vector<std::string>>();
    const bool recording = j.value("status", std::string("complete")) == "recording";
    std::int64_t n = json_integer<std::int64_t>(j.at("n_samples"), "n_samples", meta.string());
    const auto events = recording ? read_event_log(with_extension(path, ".events.jsonl")) : j.at("events").get<std::vector<json>>();
    for (const auto& e : events) rec.events.push_back(event_from(e, meta.string()));
    const auto f32 = meta.parent_path() / j.at("samples_file").get<std::string>();
    const auto nc = static_cast<std::int64_t>(rec.channel_names.size());
    if (!(rec.srate_hz > 0) || nc < 1) throw DataError("bad_shape", meta.string() + ": no channels or no sampling rate");
    std::ifstream bin(f32, std::ios::binary | std::ios::ate);
    if (!bin) throw DataError("not_found", "samples " + f32.string() + " not found");
    const auto bytes = static_cast<std::int64_t>(bin.tellg());
    if (recording) n = bytes / (nc * 4);  // as far as it got
    // Compared by division: n × nc × 4 overflows int64 for a hostile n (found by fuzz_recording).
    if (n < 1 || (!recording && (bytes % (nc * 4) != 0 || bytes / (nc * 4) != n)))
      throw DataError("truncated", f32.string() + ": expected 4 bytes x " + std::to_string(n) + " samples x " +
                                       std::to_string(nc) + " channels, found " + std::to_string(bytes));
    Eigen::MatrixXf samples(nc, n);
    bin.seekg(0);
    bin.read(reinterpret_cast<char*>(samples.data()), n * nc * 4);
    rec.data = samples.cast<double>();
    rec.source = f32;
    if (meta_out) *meta_out = j;
  } catch (const json::exception& e) {
    throw DataError("parse", meta.string() + ": " + e.what());
  }
  if (!rec.data.allFinite()) throw DataError("non_finite", rec.source.string() + ": NaN or infinite samples");
  sort_events(rec);
  return rec;
}

// ---- the writer -------------------------------------------------------------------------------

RawRecordingWriter::RawRecordingWriter(const fs::path& path, const SourceInfo& info, json extra, double flush_every_s)
    : json_(with_extension(path, ".json")), f32_(with_extension(path, ".f32")), events_(with_extension(path, ".events.jsonl")),
      info_(info), extra_(std::move(extra)) {
  require_positive("flush_every_s", flush_every_s);
  if (info.channel_names.empty() || !(info.srate_hz > 0))
    throw InvalidArgument("source", "'" + info.name + "'", "channels and a sampling rate to record");
  flush_every_samples_ = std::max<std::int64_t>(1, std::llround(flush_every_s * info.srate_hz));
  samples_ = std::fopen(f32_.c_str(), "wb");
  event_log_ = samples_ ? std::fopen(events_.c_str(), "wb") : nullptr;
  if (!samples_ || !event_log_) {
    if (samples_) std::fclose(samples_);
    samples_ = nullptr;
    throw DataError("write_failed", "cannot create the recording " + f32_.string() + " / " + events_.string());
  }
  write_meta("recording", extra_, json::array());
}

RawRecordingWriter::~RawRecordingWriter() {
  try {
    close();
  } catch (...) {
  }
}

void RawRecordingWriter::write_meta(const std::string& status, const json& extra, const json& events) {
  json j = base_meta(f32_, info_.srate_hz, info_.channel_names, info_.units, end_ - std::max<std::int64_t>(first_, 0), status);
  j["source"] = info_.name;
  j["events_file"] = events_.filename().string();
  j["events"] = events;
  for (auto it = extra.begin(); it != extra.end(); ++it) j[it.key()] = it.value();
  write_json_atomically(json_, j);
}

void RawRecordingWriter::append(const Chunk& c) {
  if (closed_) throw Error("data.write_failed", json_.string() + " is closed");
  if (c.data.rows() != static_cast<Eigen::Index>(info_.channel_names.size()))
    throw InvalidArgument("chunk channels", std::to_string(c.data.rows()), std::to_string(info_.channel_names.size()));
  if (first_ < 0) first_ = end_ = c.first_sample;
  std::int64_t skip = 0;
  if (c.first_sample > end_) {  // a gap: zeros, marked
    const std::int64_t gap = c.first_sample - end_;
    add_event({end_, kGapEvent, gap, "gap"});
    const std::vector<float> zeros(static_cast<std::size_t>(gap) * info_.channel_names.size(), 0.0f);
    if (std::fwrite(zeros.data(), sizeof(float), zeros.size(), samples_) != zeros.size())
      throw DataError("write_failed", "cannot write " + f32_.string());
    bytes_ += static_cast<std::int64_t>(zeros.size() * sizeof(float));
    end_ = c.first_sample;
  } else if (c.first_sample < end_) {
    skip = std::min<std::int64_t>(end_ - c.first_sample, c.data.cols());  // written already
  }
  const std::int64_t n = c.data.cols() - skip;
  if (n > 0) {
    const float* p = c.data.data() + skip * c.data.rows();  // column-major: sample-major
    const auto count = static_cast<std::size_t>(n * c.data.rows());
    if (std::fwrite(p, sizeof(float), count, samples_) != count) throw DataError("write_failed", "cannot write " + f32_.string());
    bytes_ += static_cast<std::int64_t>(count * sizeof(float));
    end_ += n;
    since_flush_ += n;
  }
  for (const auto& e : c.events)
    if (e.sample >= c.first_sample + skip) add_event(e);
  if (since_flush_ >= flush_every_samples_) flush();
}

void RawRecordingWriter::add_event(const Event& e) {
  Event f = e;
  f.sample = first_ < 0 ? 0 : e.sample - first_;
  add_file_event(f);
}

void RawRecordingWriter::add_file_event(const Event& f) {
  if (closed_) return;
  const std::string line = event_json(f).dump() + "\n";
  if (std::fputs(line.c_str(), event_log_) < 0) throw DataError("write_failed", "cannot write " + events_.string());
}

void RawRecordingWriter::flush() {
  if (closed_) return;
  since_flush_ = 0;
  if (std::fflush(samples_) != 0 || std::fflush(event_log_) != 0)
    throw DataError("write_failed", "cannot flush the recording " + f32_.string());
}

void RawRecordingWriter::close(const json& extra) {
  if (closed_) return;
  closed_ = true;
  const bool ok = std::fclose(samples_) == 0;
  std::fclose(event_log_);
  samples_ = event_log_ = nullptr;
  if (!ok) throw DataError("write_failed", "cannot write " + f32_.string());
  json events = json::array();
  for (const auto& e : read_event_log(events_)) events.push_back(e);
  json all = extra_;
  for (auto it = extra.begin(); it != extra.end(); ++it) all[it.key()] = it.value();
  write_meta("complete", all, events);
}

bool recover_raw(const fs::path& path) {
  const auto meta = with_extension(path, ".json");
  std::ifstream in(meta);
  if (!in) throw DataError("not_found", "recording " + meta.string() + " not found");
  json j;
  try {
    j = json::parse(in);
  } catch (const json::exception& e) {
    throw DataError("parse", meta.string() + ": " + e.what());
  }
  if (j.value("status", std::string("complete")) != "recording") return false;
  const auto nc = static_cast<std::int64_t>(j.at("channel_names").size());
  const auto f32 = meta.parent_path() / j.at("samples_file").get<std::string>();
  std::error_code ec;
  const auto bytes = static_cast<std::int64_t>(fs::file_size(f32, ec));
  if (ec || nc < 1) throw DataError("not_found", "samples " + f32.string() + " not found");
  const std::int64_t n = bytes / (nc * 4);
  if (n * nc * 4 != bytes) fs::resize_file(f32, static_cast<std::uintmax_t>(n * nc * 4));  // a torn last sample
  json events = json::array();
  for (const auto& e : read_event_log(with_extension(path, ".events.jsonl")))
    if (e.value("sample", std::int64_t{0}) < n) events.push_back(e);
  j["n_samples"] = n;
  j["events"] = events;
  j["status"] = "complete";
  j["recovered"] = true;
  write_json_atomically(meta, j);
  return true;
}

std::optional<Chunk> RecordedSource::read(std::int64_t max_samples) {
  auto c = inner_->read(max_samples);
  if (c) writer_.append(*c);
  return c;
}

}  // namespace reach::eeg
