#pragma once
// File replay: any Recording the readers return (exo data set, GDF/EDF/BDF, MATLAB) streamed
// as a Source at its real pace, faster, or as fast as the reader takes it, events included,
// optionally looping (sample indices keep increasing across loops).
#include <cstdint>
#include <optional>

#include "reach/eeg/recording.hpp"
#include "reach/eeg/source.hpp"

namespace reach::eeg {

struct ReplayOptions {
  double speed = 1.0;               // 1: real pace; k > 0: k× faster; 0: as fast as possible
  bool loop = false;                // start again at the end (indices and events continue)
  std::int64_t chunk_samples = 32;  // delivered in blocks (the last one of a pass may be shorter)
};

class FileReplaySource final : public Source {
public:
  // The stream starts at clock.now_s(); sample n is due at t0 + (n + 1) / (srate_hz · speed).
  // Throws InvalidArgument for options out of range and for an empty recording.
  FileReplaySource(Recording recording, const Clock& clock, ReplayOptions options = {});

  const SourceInfo& info() const override { return info_; }
  // Samples are the recording's values as float. Events keep their code, label and duration;
  // Event::sample becomes the stream index (recording sample + pass × n_samples). Events at or
  // past the recording's end are delivered with the last chunk of each pass.
  std::optional<Chunk> read(std::int64_t max_samples) override;
  bool finished() const override { return finished_; }

  const Recording& recording() const { return rec_; }
  std::int64_t passes_started() const { return pass_ + 1; }

private:
  Recording rec_;
  const Clock& clock_;
  ReplayOptions opt_;
  SourceInfo info_;
  double t0_s_;
  std::int64_t emitted_ = 0;  // stream samples delivered
  std::int64_t pass_ = 0;     // current pass over the recording
  std::size_t next_event_ = 0;
  bool finished_ = false;
};

}  // namespace reach::eeg
