#include "reach/calib/markers.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

namespace reach::calib {
namespace {

std::string at_time(std::int64_t sample, double fs) {
  std::ostringstream o;
  o << "sample " << sample << " (" << std::fixed << std::setprecision(2) << static_cast<double>(sample) / fs << " s)";
  return o.str();
}

struct Onset {
  std::int64_t sample = 0, duration = 0;
  int stimulus = 0;
};

// The marker lists must name every stimulus's flicker and one cue, or one per stimulus.
void check_marker_lists(const ProtocolMarkers& markers, int n_stimuli) {
  if (static_cast<int>(markers.flicker.size()) != n_stimuli)
    throw MarkerError("events.flicker", "the protocol has " + std::to_string(n_stimuli) + " stimuli; " +
                                            std::to_string(markers.flicker.size()) + " flicker markers were given");
  if (markers.cue.size() != 1 && static_cast<int>(markers.cue.size()) != n_stimuli)
    throw MarkerError("events.cue", "give one cue marker, or one per stimulus (" + std::to_string(n_stimuli) + ")");
  if (!(markers.flicker_s > 0 && markers.latency_s >= 0))
    throw MarkerError("events.flicker_s", "the flicker length must be > 0 s");
}

// Every marker must occur in the recording's events.
void check_markers_occur(const eeg::Recording& recording, const ProtocolMarkers& markers, int n_stimuli) {
  const auto& events = recording.events;
  auto occurs = [&](const Marker& m) { return std::any_of(events.begin(), events.end(), [&](const auto& e) { return m.matches(e); }); };
  for (int s = 0; s < n_stimuli; ++s)
    if (!occurs(markers.flicker[static_cast<std::size_t>(s)]))
      throw MarkerError("events.flicker." + std::to_string(s),
                        "the flicker marker of stimulus " + std::to_string(s) + " (" +
                            markers.flicker[static_cast<std::size_t>(s)].text() + ") occurs nowhere in " +
                            recording.source.filename().string());
  for (std::size_t k = 0; k < markers.cue.size(); ++k)
    if (!occurs(markers.cue[k]))
      throw MarkerError(markers.cue.size() == 1 ? "events.cue" : "events.cue." + std::to_string(k),
                        "the cue marker (" + markers.cue[k].text() + ") occurs nowhere in " +
                            recording.source.filename().string());
}

// The flicker onsets, each with the cue before it.
struct CuedOnsets {
  std::vector<Onset> flickers;
  std::vector<std::int64_t> cues;  // one per flicker onset
};

// Walks the events in time: a cue opens a trial, the next flicker onset closes it.
CuedOnsets cued_onsets(const std::vector<eeg::Event>& events, const ProtocolMarkers& markers, int n_stimuli,
                       double fs) {
  CuedOnsets w;
  std::int64_t cue_sample = -1;  // the open cue, -1: none (event samples are >= 0)
  int cue_stimulus = -1;
  for (const auto& e : events) {
    for (std::size_t k = 0; k < markers.cue.size(); ++k)
      if (markers.cue[k].matches(e)) {
        cue_sample = e.sample;
        cue_stimulus = markers.cue.size() == 1 ? -1 : static_cast<int>(k);
      }
    for (int s = 0; s < n_stimuli; ++s) {
      if (!markers.flicker[static_cast<std::size_t>(s)].matches(e)) continue;
      if (cue_sample < 0)
        throw MarkerError("events.cue", "the flicker of stimulus " + std::to_string(s) + " at " + at_time(e.sample, fs) +
                                            " has no cue marker before it");
      if (cue_stimulus >= 0 && cue_stimulus != s)
        throw MarkerError("events.cue", "the cue at " + at_time(cue_sample, fs) + " names stimulus " +
                                            std::to_string(cue_stimulus) + " but stimulus " + std::to_string(s) +
                                            " flickers after it");
      w.flickers.push_back({e.sample, e.duration_samples > 0 ? e.duration_samples : std::lround(markers.flicker_s * fs), s});
      w.cues.push_back(cue_sample);
      cue_sample = -1;
    }
  }
  return w;
}

}  // namespace

std::string Marker::text() const { return code ? "code " + std::to_string(*code) : "label '" + label + "'"; }

ProtocolMarkers server_markers(int n_stimuli) {
  ProtocolMarkers m;
  for (int s = 0; s < n_stimuli; ++s) {
    m.cue.push_back({kCueEventBase + s, ""});
    m.flicker.push_back({kFlickerEventBase + s, ""});
  }
  return m;
}

CalibrationRecording recording_from_markers(eeg::Recording recording, const ProtocolMarkers& markers, int n_stimuli) {
  const double fs = recording.srate_hz;
  if (!(fs > 0)) throw MarkerError("source.recording_id", "the recording has no sampling rate");
  check_marker_lists(markers, n_stimuli);
  eeg::sort_events(recording);
  check_markers_occur(recording, markers, n_stimuli);

  const CuedOnsets w = cued_onsets(recording.events, markers, n_stimuli, fs);
  const std::vector<Onset>& flickers = w.flickers;
  const std::vector<std::int64_t>& cues = w.cues;
  const auto n = static_cast<int>(flickers.size());
  if (n < 2 * n_stimuli || n % n_stimuli != 0)
    throw MarkerError("events", "the protocol is blocks of " + std::to_string(n_stimuli) +
                                    " trials (one per stimulus, at least 2 blocks); the markers give " + std::to_string(n) +
                                    " flicker onsets with a cue");
  CalibrationRecording out;
  out.params.n_blocks = n / n_stimuli;
  out.params.n_stimuli = n_stimuli;
  out.params.latency_s = markers.latency_s;
  std::int64_t min_cue = flickers[0].sample - cues[0], min_flicker = flickers[0].duration;
  for (int i = 0; i < n; ++i) {
    const int block = i / n_stimuli;
    const auto& f = flickers[static_cast<std::size_t>(i)];
    for (int j = block * n_stimuli; j < i; ++j)
      if (flickers[static_cast<std::size_t>(j)].stimulus == f.stimulus)
        throw MarkerError("events", "block " + std::to_string(block + 1) + " (trials " + std::to_string(block * n_stimuli + 1) +
                                        "-" + std::to_string((block + 1) * n_stimuli) + ") has stimulus " +
                                        std::to_string(f.stimulus) + " twice (at " +
                                        at_time(flickers[static_cast<std::size_t>(j)].sample, fs) + " and " +
                                        at_time(f.sample, fs) + "); each block shows every stimulus once");
    min_cue = std::min(min_cue, f.sample - cues[static_cast<std::size_t>(i)]);
    min_flicker = std::min(min_flicker, f.duration);
    ScheduledTrial t;
    t.block = block;
    t.trial = i % n_stimuli;
    t.stimulus = f.stimulus;
    t.cue_s = static_cast<double>(cues[static_cast<std::size_t>(i)]) / fs;
    t.flicker_s = static_cast<double>(f.sample) / fs;
    t.end_s = static_cast<double>(f.sample + f.duration) / fs;
    out.trials.push_back(t);
  }
  out.params.cue_s = static_cast<double>(min_cue) / fs;
  out.params.flicker_s = static_cast<double>(min_flicker) / fs;
  out.recording = std::move(recording);
  return out;
}

}  // namespace reach::calib
