#pragma once
// The offline calibration experiment, as the paper runs it: blocks of one trial per
// stimulus in a seeded random order, each a cue then flicker, a rest between blocks. It runs
// against any EEG source; the injected clock sets the pace (real time for a person, as fast as
// the CPU allows with a SimulatedClock). The raw recording is kept, so a model can be
// retrained later with other parameters without the subject.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <vector>

#include <nlohmann/json.hpp>

#include "reach/calib/train.hpp"
#include "reach/eeg/source.hpp"
#include "reach/eeg/virtual_subject.hpp"

namespace reach::calib {

struct ProtocolParams {
  int n_blocks = 4;          // ≥ 2 (leave-one-block-out needs two)
  int n_stimuli = 8;         // one trial per stimulus per block
  double cue_s = 2.0;        // red square around the target, no flicker
  double flicker_s = 7.0;    // all stimuli flicker
  double rest_s = 5.0;       // between blocks (the paper gives no length)
  double lead_in_s = 1.0;    // before the first cue, so the filters and the subject settle
  double latency_s = 0.14;   // visual latency: each cut trial runs to flicker end + latency
  std::uint64_t seed = 1;    // trial order
};

struct ScheduledTrial {
  int block = 0;          // 0-based
  int trial = 0;          // 0-based within the block
  int stimulus = 0;       // 0..n_stimuli−1 (index = 2·class + (low ? 1 : 0))
  double cue_s = 0.0;     // cue onset, seconds from the first sample
  double flicker_s = 0.0; // flicker onset
  double end_s = 0.0;     // flicker end
};

// The trials of the protocol in time order; each block a permutation of the stimuli drawn
// with a portable RNG (the same seed gives the same order on every platform).
std::vector<ScheduledTrial> calibration_schedule(const ProtocolParams& params);
double schedule_duration_s(const ProtocolParams& params);  // last flicker end + latency + rest

// Where a scripted subject looks: at the cued stimulus during its flicker, nowhere otherwise.
std::vector<eeg::ScriptedGaze::Segment> gaze_schedule(const std::vector<ScheduledTrial>& trials);

enum class Phase { lead_in, cue, flicker, rest, done };
const char* to_string(Phase phase);

struct ProgressEvent {
  Phase phase = Phase::lead_in;
  int block = 0, trial = 0, stimulus = -1;  // the trial the phase belongs to (-1: none)
  int n_blocks = 0, n_trials_per_block = 0;
  double t_s = 0.0;                         // protocol time of the phase change
};

struct CalibrationRecording {
  ProtocolParams params;
  std::vector<ScheduledTrial> trials;
  eeg::Recording recording;  // raw samples (n_channels, n) from the first sample pulled, with the
                             // source's events and the protocol's cue/flicker markers
};

// Marker codes the protocol writes into the recording (+ stimulus index for cue and flicker).
inline constexpr int kCueEventBase = 0x2000;
inline constexpr int kFlickerEventBase = 0x2100;
inline constexpr int kRestEvent = 0x2200;  // the rest after a block

// The marker of a phase change (cue, flicker onset, rest; none for the others), at the sample of
// its protocol time, lasting its phase.
std::optional<eeg::Event> protocol_marker(const ProgressEvent& e, const ProtocolParams& params, double srate_hz);

struct RecordLimits {
  double stall_s = 2.0;   // no data for this long (clock time): the run stops with an error
  double poll_s = 0.005;  // clock sleep between empty reads
};

// Pulls the source through the whole schedule. A gap or rewind in its sample indices, a stall
// or an ended source stops it with a DataError naming what happened and when (calibration data
// must be contiguous: nothing is filled in).
CalibrationRecording record_calibration(eeg::Source& source, eeg::Clock& clock, const ProtocolParams& params,
                                        const std::function<void(const ProgressEvent&)>& progress = {},
                                        const RecordLimits& limits = {});

// A calibration recording on disk: <path>.f32 (little-endian float32, sample-major,
// interleaved, as the shared data set) and <path>.json (format_version, sampling rate,
// channel names, events, the protocol and its schedule). Samples come from float32 sources,
// so the round trip is exact. Throws DataError naming the file on any failure.
void save_recording(const CalibrationRecording& rec, const std::filesystem::path& path);
CalibrationRecording load_recording(const std::filesystem::path& path);  // path with or without .json
// The protocol and schedule as they go into PATH.json (eeg::save_raw's extra, or a writer's).
nlohmann::json protocol_json(const CalibrationRecording& rec);

// Cuts every trial to flicker end + latency and trains (train()). Each trial starts at flicker
// onset for zero-phase epochs; for causal ones (the default) cue_s earlier, and
// params.features.lead_s is set to match.
TrainResult train_from_recording(const CalibrationRecording& rec, TrainParams params = {});

}  // namespace reach::calib
