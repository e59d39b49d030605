#include "reach/calib/protocol.hpp"

#include <bit>
#include <cmath>
#include <fstream>
#include <utility>
#include <numeric>
#include <string>

#include "reach/core/errors.hpp"
#include "reach/core/gmm.hpp"
#include "reach/eeg/json_integer.hpp"
#include "reach/eeg/raw_recording.hpp"

#include <nlohmann/json.hpp>

namespace reach::calib {

namespace {

template <class T> T integer(const nlohmann::json& v, const char* name) {
  return eeg::json_integer<T>(v, name, "calibration recording");
}

void check(const ProtocolParams& p) {
  require_within("n_blocks", p.n_blocks, 2, 100);
  require_within("n_stimuli", p.n_stimuli, 2, 64);
  require_within("cue_s", p.cue_s, 0.0, 60.0);
  require_within("flicker_s", p.flicker_s, 0.5, 60.0);
  require_within("rest_s", p.rest_s, 0.0, 600.0);
  require_within("lead_in_s", p.lead_in_s, 0.0, 60.0);
  require_within("latency_s", p.latency_s, 0.0, 1.0);
}
}  // namespace

std::optional<eeg::Event> protocol_marker(const ProgressEvent& e, const ProtocolParams& params, double srate_hz) {
  const auto at = std::lround(e.t_s * srate_hz);
  switch (e.phase) {
    case Phase::cue:
      return eeg::Event{at, kCueEventBase + e.stimulus, std::lround(params.cue_s * srate_hz), "cue:" + std::to_string(e.stimulus)};
    case Phase::flicker:
      return eeg::Event{at, kFlickerEventBase + e.stimulus, std::lround(params.flicker_s * srate_hz),
                        "flicker:" + std::to_string(e.stimulus)};
    case Phase::rest: return eeg::Event{at, kRestEvent, std::lround(params.rest_s * srate_hz), "rest"};
    default: return std::nullopt;
  }
}

const char* to_string(Phase phase) {
  switch (phase) {
    case Phase::lead_in: return "lead_in";
    case Phase::cue: return "cue";
    case Phase::flicker: return "flicker";
    case Phase::rest: return "rest";
    case Phase::done: return "done";
  }
  return "?";
}

std::vector<ScheduledTrial> calibration_schedule(const ProtocolParams& p) {
  check(p);
  core::PortableRng rng(p.seed);
  std::vector<ScheduledTrial> out;
  double t = p.lead_in_s;
  for (int b = 0; b < p.n_blocks; ++b) {
    std::vector<int> order(static_cast<std::size_t>(p.n_stimuli));
    std::iota(order.begin(), order.end(), 0);
    for (std::size_t i = order.size() - 1; i > 0; --i)  // Fisher–Yates
      std::swap(order[i], order[static_cast<std::size_t>(rng.below(i + 1))]);
    for (int k = 0; k < p.n_stimuli; ++k) {
      ScheduledTrial s{b, k, order[static_cast<std::size_t>(k)], t, t + p.cue_s, t + p.cue_s + p.flicker_s};
      out.push_back(s);
      t = s.end_s;
    }
    t += p.rest_s;
  }
  return out;
}

double schedule_duration_s(const ProtocolParams& p) {
  const auto trials = calibration_schedule(p);
  return trials.back().end_s + p.latency_s + p.rest_s;
}

std::vector<eeg::ScriptedGaze::Segment> gaze_schedule(const std::vector<ScheduledTrial>& trials) {
  std::vector<eeg::ScriptedGaze::Segment> g;
  for (const auto& t : trials) {
    g.push_back({t.flicker_s, t.stimulus});
    g.push_back({t.end_s, eeg::kNoGaze});
  }
  return g;
}

namespace {

// A phase change of the protocol: at t, the phase starts (trial: its index, -1 for none).
struct Mark {
  double t;
  Phase phase;
  int trial;
};

// The phase changes of a schedule in time order.
std::vector<Mark> phase_marks(const std::vector<ScheduledTrial>& trials) {
  std::vector<Mark> marks{{0.0, Phase::lead_in, -1}};
  for (std::size_t i = 0; i < trials.size(); ++i) {
    const auto& t = trials[i];
    marks.push_back({t.cue_s, Phase::cue, static_cast<int>(i)});
    marks.push_back({t.flicker_s, Phase::flicker, static_cast<int>(i)});
    const bool block_ends = i + 1 == trials.size() || trials[i + 1].block != t.block;
    if (block_ends) marks.push_back({t.end_s, Phase::rest, static_cast<int>(i)});
  }
  return marks;
}

// A chunk must have the source's channels and continue the recording at sample `expected`.
void check_chunk(const eeg::Chunk& c, const std::string& source, Eigen::Index n_ch, std::int64_t expected) {
  if (c.data.rows() != n_ch)
    throw DataError("bad_shape", "calibration: source '" + source + "' sent " + std::to_string(c.data.rows()) +
                                     " channels, its info says " + std::to_string(n_ch));
  if (c.first_sample != expected)
    throw DataError("gap", "calibration: source '" + source + "' jumped from sample " +
                               std::to_string(expected) + " to " + std::to_string(c.first_sample) +
                               "; calibration data must be contiguous");
}

// The protocol's markers, the same the progress events give (protocol_marker).
void append_protocol_markers(const std::vector<Mark>& marks, const std::vector<ScheduledTrial>& trials,
                             const ProtocolParams& params, double fs, std::vector<eeg::Event>& events) {
  for (const auto& m : marks) {
    ProgressEvent e;
    e.phase = m.phase;
    e.t_s = m.t;
    if (m.trial >= 0) e.stimulus = trials[static_cast<std::size_t>(m.trial)].stimulus;
    if (auto ev = protocol_marker(e, params, fs)) events.push_back(*ev);
  }
}

}  // namespace

CalibrationRecording record_calibration(eeg::Source& source, eeg::Clock& clock, const ProtocolParams& params,
                                        const std::function<void(const ProgressEvent&)>& progress,
                                        const RecordLimits& limits) {
  CalibrationRecording rec;
  rec.params = params;
  rec.trials = calibration_schedule(params);
  const eeg::SourceInfo& info = source.info();
  const double fs = info.srate_hz;
  require_positive("source.srate_hz", fs);
  const auto n_total = static_cast<std::int64_t>(std::ceil(schedule_duration_s(params) * fs));
  const auto n_ch = static_cast<Eigen::Index>(info.channel_names.size());

  const std::vector<Mark> marks = phase_marks(rec.trials);
  std::size_t next_mark = 0;
  auto emit_until = [&](double t_s) {
    for (; next_mark < marks.size() && marks[next_mark].t <= t_s; ++next_mark) {
      if (!progress) continue;
      const Mark& m = marks[next_mark];
      ProgressEvent e;
      e.phase = m.phase;
      e.n_blocks = params.n_blocks;
      e.n_trials_per_block = params.n_stimuli;
      e.t_s = m.t;
      if (m.trial >= 0) {
        const auto& t = rec.trials[static_cast<std::size_t>(m.trial)];
        e.block = t.block, e.trial = t.trial, e.stimulus = t.stimulus;
      }
      progress(e);
    }
  };

  Eigen::MatrixXd data(n_ch, n_total);
  std::vector<eeg::Event> events;
  std::int64_t got = 0, first = -1;
  double last_data_s = clock.now_s();
  while (got < n_total) {
    std::optional<eeg::Chunk> c = source.read(n_total - got);
    if (!c || c->n_samples() == 0) {
      if (source.finished())
        throw DataError("ended", "calibration: source '" + info.name + "' ended after " + std::to_string(got) +
                                     " of " + std::to_string(n_total) + " samples");
      if (clock.now_s() - last_data_s > limits.stall_s)
        throw DataError("stalled", "calibration: source '" + info.name + "' sent no data for " +
                                       detail::to_text(clock.now_s() - last_data_s) + " s at sample " +
                                       std::to_string(got));
      clock.sleep_until(clock.now_s() + limits.poll_s);
      continue;
    }
    if (first < 0) first = c->first_sample;
    check_chunk(*c, info.name, n_ch, first + got);
    const std::int64_t n = std::min(c->n_samples(), n_total - got);
    data.middleCols(got, n) = c->data.leftCols(n).cast<double>();
    for (auto ev : c->events) {
      ev.sample -= first;
      if (ev.sample >= 0 && ev.sample < got + n) events.push_back(std::move(ev));
    }
    got += n;
    last_data_s = clock.now_s();
    emit_until(static_cast<double>(got) / fs);
  }
  if (!data.allFinite())
    throw DataError("non_finite", "calibration: source '" + info.name + "' sent NaN or infinite samples");
  append_protocol_markers(marks, rec.trials, params, fs, events);
  rec.recording.srate_hz = fs;
  rec.recording.channel_names = info.channel_names;
  rec.recording.data = std::move(data);
  rec.recording.events = std::move(events);
  eeg::sort_events(rec.recording);
  if (progress) {
    ProgressEvent e;
    e.phase = Phase::done;
    e.n_blocks = params.n_blocks;
    e.n_trials_per_block = params.n_stimuli;
    e.t_s = static_cast<double>(n_total) / fs;
    progress(e);
  }
  return rec;
}

void save_recording(const CalibrationRecording& rec, const std::filesystem::path& path) {
  eeg::save_raw(rec.recording, path, protocol_json(rec));
}

nlohmann::json protocol_json(const CalibrationRecording& rec) {
  nlohmann::json j;
  const ProtocolParams& p = rec.params;
  j["protocol"] = {{"n_blocks", p.n_blocks}, {"n_stimuli", p.n_stimuli}, {"cue_s", p.cue_s}, {"flicker_s", p.flicker_s},
                   {"rest_s", p.rest_s}, {"lead_in_s", p.lead_in_s}, {"latency_s", p.latency_s}, {"seed", p.seed}};
  j["trials"] = nlohmann::json::array();
  for (const auto& t : rec.trials)
    j["trials"].push_back({{"block", t.block}, {"trial", t.trial}, {"stimulus", t.stimulus}, {"cue_s", t.cue_s},
                           {"flicker_s", t.flicker_s}, {"end_s", t.end_s}});
  return j;
}

CalibrationRecording load_recording(const std::filesystem::path& path) {
  CalibrationRecording rec;
  nlohmann::json j;
  rec.recording = eeg::load_raw(path, &j);
  const std::string meta = eeg::with_extension(path, ".json").string();
  try {
    if (!j.contains("protocol")) throw DataError("parse", meta + ": not a calibration recording (no protocol)");
    const auto& pj = j.at("protocol");
    rec.params = {integer<int>(pj.at("n_blocks"), "n_blocks"), integer<int>(pj.at("n_stimuli"), "n_stimuli"), pj.at("cue_s").get<double>(),
                  pj.at("flicker_s").get<double>(), pj.at("rest_s").get<double>(), pj.at("lead_in_s").get<double>(),
                  pj.at("latency_s").get<double>(), integer<std::uint64_t>(pj.at("seed"), "seed")};
    for (const auto& t : j.at("trials"))
      rec.trials.push_back({integer<int>(t.at("block"), "block"), integer<int>(t.at("trial"), "trial"), integer<int>(t.at("stimulus"), "stimulus"),
                            t.at("cue_s").get<double>(), t.at("flicker_s").get<double>(), t.at("end_s").get<double>()});
  } catch (const nlohmann::json::exception& e) {
    throw DataError("parse", meta + ": " + e.what());
  }
  return rec;
}

TrainResult train_from_recording(const CalibrationRecording& rec, TrainParams params) {
  const double fs = rec.recording.srate_hz;
  // A causal filter is warmed up on the cue before each flicker, as the online decoder's filter
  // has been running long before any decision; zero-phase epochs are cut at onset, as offline
  // filtering pads their edges itself.
  params.features.lead_s = params.features.epoch_filter == core::EpochFilter::causal ? rec.params.cue_s : 0.0;
  const auto lead = static_cast<Eigen::Index>(std::lround(params.features.lead_s * fs));
  const auto n = lead + static_cast<Eigen::Index>(std::lround((rec.params.flicker_s + rec.params.latency_s) * fs));
  std::vector<Eigen::MatrixXd> trials;
  std::vector<int> stimuli, blocks;
  for (const auto& t : rec.trials) {
    const auto start = static_cast<Eigen::Index>(std::lround(t.flicker_s * fs)) - lead;
    if (start < 0)
      throw DataError("truncated", "calibration recording starts " + std::to_string(-start) + " samples too late for the " +
                                       "filter lead before block " + std::to_string(t.block) + " trial " + std::to_string(t.trial));
    if (start + n > rec.recording.data.cols())
      throw DataError("truncated", "calibration recording ends at sample " + std::to_string(rec.recording.data.cols()) +
                                       ", before the end of block " + std::to_string(t.block) + " trial " +
                                       std::to_string(t.trial));
    trials.push_back(rec.recording.data.middleCols(start, n));
    stimuli.push_back(t.stimulus);
    blocks.push_back(t.block);
  }
  params.features.srate_hz = fs;
  params.channel_names = rec.recording.channel_names;
  return train(trials, stimuli, blocks, params);
}

}  // namespace reach::calib
