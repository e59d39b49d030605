// The calibration protocol read back from a recording's markers, as a lab's own stimulus
// software would have written them: any codes, or labels, mapped by the request.
#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "reach/calib/markers.hpp"
#include "reach/calib/protocol.hpp"
#include "reach/eeg/virtual_subject.hpp"

namespace {

using namespace reach;
using namespace reach::calib;

// A 2-block calibration of virtual subject 4 (the server's own markers and schedule).
const CalibrationRecording& recorded() {
  static const CalibrationRecording rec = [] {
    ProtocolParams p;
    p.n_blocks = 2;
    eeg::SimulatedClock clock;
    eeg::VirtualSubject subject(eeg::VirtualSubjectConfig::for_subject(4),
                                std::make_shared<eeg::ScriptedGaze>(gaze_schedule(calibration_schedule(p))), clock);
    return record_calibration(subject, clock, p);
  }();
  return rec;
}

// The recording as another lab's software marks it: OpenViBE codes, one cue code, no durations.
eeg::Recording relabelled(const eeg::Recording& in, bool by_label) {
  eeg::Recording out = in;
  out.events.clear();
  for (const auto& e : in.events) {
    if (e.code >= kCueEventBase && e.code < kCueEventBase + 8)
      out.events.push_back({e.sample, 32779, 0, by_label ? "VisualStimulationStart" : ""});
    else if (e.code >= kFlickerEventBase && e.code < kFlickerEventBase + 8)
      out.events.push_back({e.sample, 33024 + (e.code - kFlickerEventBase), 0,
                            by_label ? "Label_0" + std::to_string(e.code - kFlickerEventBase) : ""});
    else
      out.events.push_back(e);  // the subject's own markers stay, and are ignored
  }
  return out;
}

ProtocolMarkers openvibe_codes() {
  ProtocolMarkers m;
  m.cue = {{32779, ""}};
  for (int s = 0; s < 8; ++s) m.flicker.push_back({33024 + s, ""});
  return m;
}

std::string field_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const MarkerError& e) {
    EXPECT_EQ(e.code(), "data.markers");
    return e.field() + ": " + e.what();
  }
  return "(no error)";
}

TEST(CalibrationMarkers, ServerMarkers_GiveTheScheduleAndTheSameModel) {
  const CalibrationRecording& rec = recorded();
  const CalibrationRecording back = recording_from_markers(rec.recording, server_markers());
  ASSERT_EQ(back.trials.size(), rec.trials.size());
  const double fs = rec.recording.srate_hz;
  for (std::size_t i = 0; i < rec.trials.size(); ++i) {
    EXPECT_EQ(back.trials[i].block, rec.trials[i].block) << i;
    EXPECT_EQ(back.trials[i].trial, rec.trials[i].trial) << i;
    EXPECT_EQ(back.trials[i].stimulus, rec.trials[i].stimulus) << i;
    EXPECT_NEAR(back.trials[i].cue_s, rec.trials[i].cue_s, 0.5 / fs) << i;
    EXPECT_NEAR(back.trials[i].flicker_s, rec.trials[i].flicker_s, 0.5 / fs) << i;
    EXPECT_NEAR(back.trials[i].end_s, rec.trials[i].end_s, 1.0 / fs) << i;
  }
  EXPECT_EQ(back.params.n_blocks, 2);
  EXPECT_NEAR(back.params.cue_s, rec.params.cue_s, 1.0 / fs);
  EXPECT_NEAR(back.params.flicker_s, rec.params.flicker_s, 1.0 / fs);
  const TrainResult a = train_from_recording(rec), b = train_from_recording(back);
  EXPECT_EQ(a.report.cca_accuracy, b.report.cca_accuracy);
  EXPECT_EQ(a.report.brightness_accuracy, b.report.brightness_accuracy);
  EXPECT_EQ(a.model.provenance.data_digest, b.model.provenance.data_digest);
}

TEST(CalibrationMarkers, AnotherLabsCodesOrLabels_GiveTheSameTrials) {
  const CalibrationRecording& rec = recorded();
  const TrainResult want = train_from_recording(rec);
  // Codes, one cue code for all stimuli, no durations (the flicker length is the request's).
  const CalibrationRecording by_code = recording_from_markers(relabelled(rec.recording, false), openvibe_codes());
  // Labels (annotation texts), matched whatever their code.
  ProtocolMarkers labels;
  labels.cue = {{std::nullopt, "VisualStimulationStart"}};
  for (int s = 0; s < 8; ++s) labels.flicker.push_back({std::nullopt, "Label_0" + std::to_string(s)});
  const CalibrationRecording by_label = recording_from_markers(relabelled(rec.recording, true), labels);
  for (const auto* got : {&by_code, &by_label}) {
    ASSERT_EQ(got->trials.size(), rec.trials.size());
    for (std::size_t i = 0; i < rec.trials.size(); ++i) EXPECT_EQ(got->trials[i].stimulus, rec.trials[i].stimulus) << i;
    const TrainResult r = train_from_recording(*got);
    EXPECT_EQ(r.report.cca_accuracy, want.report.cca_accuracy);
    EXPECT_EQ(r.report.brightness_accuracy, want.report.brightness_accuracy);
  }
}

TEST(CalibrationMarkers, WhatIsMissingOrWrong_IsNamedWithItsField) {
  const eeg::Recording lab = relabelled(recorded().recording, false);
  // A flicker code the file does not have.
  ProtocolMarkers m = openvibe_codes();
  m.flicker[5].code = 40000;
  EXPECT_EQ(field_of([&] { recording_from_markers(lab, m); }).rfind("events.flicker.5: ", 0), 0u);
  // A cue code the file does not have.
  m = openvibe_codes();
  m.cue[0].code = 1;
  EXPECT_EQ(field_of([&] { recording_from_markers(lab, m); }).rfind("events.cue: ", 0), 0u);
  // Seven flicker markers for eight stimuli.
  m = openvibe_codes();
  m.flicker.pop_back();
  EXPECT_EQ(field_of([&] { recording_from_markers(lab, m); }).rfind("events.flicker: ", 0), 0u);
  // A flicker whose cue is missing.
  eeg::Recording no_cue = lab;
  const auto first_cue = std::find_if(no_cue.events.begin(), no_cue.events.end(), [](const auto& e) { return e.code == 32779; });
  no_cue.events.erase(first_cue);
  const std::string why = field_of([&] { recording_from_markers(no_cue, openvibe_codes()); });
  EXPECT_EQ(why.rfind("events.cue: ", 0), 0u) << why;
  EXPECT_NE(why.find("no cue marker before it"), std::string::npos) << why;
  // A block that shows one stimulus twice (the second trial's flicker relabelled as the first's).
  eeg::Recording twice = lab;
  std::vector<eeg::Event*> flickers;
  for (auto& e : twice.events)
    if (e.code >= 33024 && e.code < 33032) flickers.push_back(&e);
  flickers[1]->code = flickers[0]->code;
  const std::string dup = field_of([&] { recording_from_markers(twice, openvibe_codes()); });
  EXPECT_NE(dup.find("block 1"), std::string::npos) << dup;
  EXPECT_NE(dup.find("twice"), std::string::npos) << dup;
  // A trial short of whole blocks.
  eeg::Recording short_of = lab;
  short_of.events.erase(std::find_if(short_of.events.begin(), short_of.events.end(),
                                     [&](const auto& e) { return e.code == flickers.back()->code && e.sample == flickers.back()->sample; }));
  const std::string few = field_of([&] { recording_from_markers(short_of, openvibe_codes()); });
  EXPECT_EQ(few.rfind("events: ", 0), 0u) << few;
  EXPECT_NE(few.find("15 flicker onsets"), std::string::npos) << few;
  // Per-stimulus cues must name the stimulus that follows.
  ProtocolMarkers per = server_markers();
  eeg::Recording crossed = recorded().recording;
  for (auto& e : crossed.events)
    if (e.code == kCueEventBase + recorded().trials[0].stimulus) {
      e.code = kCueEventBase + recorded().trials[1].stimulus;
      break;
    }
  const std::string crossed_why = field_of([&] { recording_from_markers(crossed, per); });
  EXPECT_NE(crossed_why.find("names stimulus"), std::string::npos) << crossed_why;
}

}  // namespace
