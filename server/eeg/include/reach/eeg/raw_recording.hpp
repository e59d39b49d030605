#pragma once
// The server's own recording layout, for calibrations and sessions alike: PATH.f32 (the samples,
// little-endian float32, sample-major, channels interleaved as in the shared data set) beside
// PATH.json (format_version 1, samples_file, srate_hz, channel_names, units, n_samples, events,
// status, and whatever the writer adds: a calibration's protocol and schedule, a session's id).
//
// RawRecordingWriter writes one as it runs: samples and events are appended (events to
// PATH.events.jsonl, one JSON object a line) and flushed at least every flush_every_s of stream
// time, so a process killed mid-run loses at most that; PATH.json says "status": "recording"
// until close() rewrites it complete ("status": "complete", every event, n_samples). A
// recording left "recording" by a crash is made readable by recover_raw(). Memory stays bounded
// whatever the length: nothing but the open files is held.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "reach/eeg/recording.hpp"
#include "reach/eeg/source.hpp"

namespace reach::eeg {

// PATH with its extension replaced (PATH.json → PATH.f32).
std::filesystem::path with_extension(const std::filesystem::path& path, const std::string& ext);

// A whole recording at once (the samples are stored as float32). Throws DataError
// "data.write_failed" naming the file.
void save_raw(const Recording& rec, const std::filesystem::path& path, const nlohmann::json& extra = nlohmann::json::object());

// Reads PATH.json (path with or without .json) and its samples; the JSON as read in *meta when
// given. Throws DataError naming the file on any failure ("data.not_found", "data.parse",
// "data.truncated", "data.bad_shape", "data.non_finite"); a recording still "recording" is read
// up to its last whole sample.
Recording load_raw(const std::filesystem::path& path, nlohmann::json* meta = nullptr);

class RawRecordingWriter {
public:
  // Creates PATH.f32, PATH.events.jsonl and PATH.json (status "recording"); extra goes into the
  // JSON as it is. Throws DataError "data.write_failed" naming the file.
  RawRecordingWriter(const std::filesystem::path& path, const SourceInfo& info,
                     nlohmann::json extra = nlohmann::json::object(), double flush_every_s = 1.0);
  ~RawRecordingWriter();  // close()s, swallowing errors (call close() to see them)
  RawRecordingWriter(const RawRecordingWriter&) = delete;
  RawRecordingWriter& operator=(const RawRecordingWriter&) = delete;

  // The chunk's samples and its own events. Sample 0 of the file is the first chunk's first
  // stream sample; later stream indices keep their distance from it: a gap the source left is
  // filled with zeros and marked with an event kGapEvent lasting the gap, samples delivered
  // twice are written once.
  void append(const Chunk& chunk);
  // An event at a stream sample (e.g. end_sample(): "now"); before the first chunk, sample 0.
  void add_event(const Event& event);
  void add_file_event(const Event& event);  // its sample counted from the file's first sample
  std::int64_t end_sample() const { return end_; }  // the stream index after the last sample written
  std::int64_t bytes() const { return bytes_; }      // of samples so far
  void flush();                                       // to the operating system, now
  // Finishes PATH.json (status "complete", every event, n_samples), adding `extra`; idempotent.
  void close(const nlohmann::json& extra = nlohmann::json::object());
  const std::filesystem::path& json_path() const { return json_; }
  const std::filesystem::path& samples_path() const { return f32_; }

private:
  void write_meta(const std::string& status, const nlohmann::json& extra, const nlohmann::json& events);
  std::filesystem::path json_, f32_, events_;
  SourceInfo info_;
  nlohmann::json extra_;
  std::FILE* samples_ = nullptr;
  std::FILE* event_log_ = nullptr;
  std::int64_t first_ = -1, end_ = 0, bytes_ = 0;
  std::int64_t flush_every_samples_ = 512, since_flush_ = 0;
  bool closed_ = false;
};

inline constexpr int kGapEvent = 0x0FFE;  // samples the source did not deliver (zeros written)

// A recording a crash left "recording": n_samples from the whole samples in PATH.f32 (a torn
// last sample is cut off), events from PATH.events.jsonl (a torn last line skipped), status
// "complete" with "recovered": true. Returns false when it was complete already. Throws
// DataError naming the file when it cannot be read or written.
bool recover_raw(const std::filesystem::path& path);

// A source whose every chunk is also written to a RawRecordingWriter, as it is read. It owns
// the inner source, or borrows one that outlives it.
class RecordedSource final : public Source {
public:
  RecordedSource(std::unique_ptr<Source> inner, RawRecordingWriter& writer)
      : owned_(std::move(inner)), inner_(owned_.get()), writer_(writer) {}
  RecordedSource(Source& inner, RawRecordingWriter& writer) : inner_(&inner), writer_(writer) {}
  const SourceInfo& info() const override { return inner_->info(); }
  std::optional<Chunk> read(std::int64_t max_samples) override;
  bool finished() const override { return inner_->finished(); }

private:
  std::unique_ptr<Source> owned_;
  Source* inner_;
  RawRecordingWriter& writer_;
};

}  // namespace reach::eeg
