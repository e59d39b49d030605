#pragma once
// The calibration protocol read from a recording's markers: for a lab that ran the protocol with
// its own stimulus software (OpenViBE, PsychoPy, ...) and recorded a GDF/EDF/BDF file. The
// request says which event stands for the cue and which for the flicker of each stimulus; the
// trials, their blocks and the protocol's timing come from the file.
#include <optional>
#include <string>
#include <vector>

#include "reach/calib/protocol.hpp"
#include "reach/core/errors.hpp"
#include "reach/eeg/recording.hpp"

namespace reach::calib {

// A recording's markers do not give the protocol. field names the request's part that is wrong
// ("events.cue", "events.flicker.5", or "events" for the whole).
class MarkerError : public DataError {
public:
  MarkerError(std::string field, const std::string& message) : DataError("markers", message), field_(std::move(field)) {}
  const std::string& field() const noexcept { return field_; }

private:
  std::string field_;
};

// One kind of event, matched by its numeric code or, when `code` is empty, by its label
// (an EDF+ annotation's text, biosig's description of a GDF code).
struct Marker {
  std::optional<int> code;
  std::string label;
  bool matches(const eeg::Event& e) const { return code ? e.code == *code : e.label == label; }
  std::string text() const;  // "code 33024" | "label 'cue'"
};

struct ProtocolMarkers {
  // One marker for every cue, or one per stimulus (then a cue must name the stimulus that
  // flickers after it).
  std::vector<Marker> cue;
  std::vector<Marker> flicker;  // one per stimulus, index 0..n_stimuli−1 (2·class + dim)
  double flicker_s = 7.0;       // flicker length when its event carries no duration
  double latency_s = 0.14;      // visual latency: each trial is cut to flicker end + latency
};

// The markers the server writes into its own calibration recordings (cue and flicker codes
// kCueEventBase + s and kFlickerEventBase + s, with durations).
ProtocolMarkers server_markers(int n_stimuli = 8);

// The trials of the recording in time order, each flicker onset with the cue before it, in
// blocks of n_stimuli trials (one per stimulus, in any order). ProtocolParams: n_blocks from the
// file, cue_s the shortest cue-to-flicker time (the causal filters' warm-up), flicker_s the
// shortest flicker, latency_s as given. Throws DataError "data.markers" naming what is missing
// or wrong: a marker that occurs nowhere (with its field, e.g. "events.flicker.5"), a flicker
// without a cue before it, a block that lacks a stimulus or has one twice, fewer than 2 blocks.
CalibrationRecording recording_from_markers(eeg::Recording recording, const ProtocolMarkers& markers,
                                            int n_stimuli = 8);

}  // namespace reach::calib
