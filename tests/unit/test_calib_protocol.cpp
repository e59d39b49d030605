// The calibration protocol: its schedule, its run against the virtual subject on a simulated
// clock, and what it does with sources that break.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "reach/calib/protocol.hpp"
#include "reach/core/errors.hpp"
#include "reach/eeg/virtual_subject.hpp"

namespace {

using namespace reach;
using namespace reach::calib;

TEST(CalibrationSchedule, EveryBlockShowsEveryStimulusOnce_InASeededOrder) {
  ProtocolParams p;
  const auto s = calibration_schedule(p);
  ASSERT_EQ(s.size(), 32u);
  for (int b = 0; b < 4; ++b) {
    std::set<int> seen;
    for (const auto& t : s)
      if (t.block == b) seen.insert(t.stimulus);
    EXPECT_EQ(seen.size(), 8u) << "block " << b;
  }
  // Timing: 2 s cue, 7 s flicker, back to back, rest between blocks.
  EXPECT_DOUBLE_EQ(s[0].cue_s, p.lead_in_s);
  EXPECT_DOUBLE_EQ(s[0].flicker_s - s[0].cue_s, 2.0);
  EXPECT_DOUBLE_EQ(s[0].end_s - s[0].flicker_s, 7.0);
  EXPECT_DOUBLE_EQ(s[1].cue_s, s[0].end_s);
  EXPECT_DOUBLE_EQ(s[8].cue_s, s[7].end_s + p.rest_s);
  // Same seed, same order; another seed, another order.
  const auto again = calibration_schedule(p);
  p.seed = 2;
  const auto other = calibration_schedule(p);
  bool same = true, differs = false;
  for (std::size_t i = 0; i < s.size(); ++i) {
    same = same && again[i].stimulus == s[i].stimulus;
    differs = differs || other[i].stimulus != s[i].stimulus;
  }
  EXPECT_TRUE(same);
  EXPECT_TRUE(differs);
}

TEST(CalibrationSchedule, FewerThanTwoBlocks_IsRefusedByName) {
  ProtocolParams p;
  p.n_blocks = 1;
  try {
    calibration_schedule(p);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.param(), "n_blocks");
  }
}

TEST(CalibrationProtocol, VirtualSubject_RecordsAndTrainsAModel) {
  ProtocolParams p;
  const auto schedule = calibration_schedule(p);
  eeg::SimulatedClock clock;
  eeg::VirtualSubject subject(eeg::VirtualSubjectConfig::for_subject(3),
                              std::make_shared<eeg::ScriptedGaze>(gaze_schedule(schedule)), clock);
  std::vector<ProgressEvent> events;
  const CalibrationRecording rec = record_calibration(subject, clock, p, [&](const ProgressEvent& e) { events.push_back(e); });
  EXPECT_EQ(rec.recording.n_channels(), 9);
  EXPECT_EQ(rec.recording.n_samples(), static_cast<long>(std::ceil(schedule_duration_s(p) * 512.0)));
  // One cue and one flicker per trial, a rest per block, lead-in and done.
  const auto count = [&](Phase ph) { return std::count_if(events.begin(), events.end(), [&](auto& e) { return e.phase == ph; }); };
  EXPECT_EQ(count(Phase::cue), 32);
  EXPECT_EQ(count(Phase::flicker), 32);
  EXPECT_EQ(count(Phase::rest), 4);
  EXPECT_EQ(count(Phase::done), 1);
  EXPECT_EQ(events.front().phase, Phase::lead_in);
  EXPECT_EQ(events.back().phase, Phase::done);
  // The protocol's markers are in the recording, at the scheduled samples.
  std::vector<const reach::eeg::Event*> flicker_markers;
  for (const auto& ev : rec.recording.events)
    if (ev.code >= kFlickerEventBase && ev.code < kFlickerEventBase + 8) flicker_markers.push_back(&ev);
  ASSERT_EQ(flicker_markers.size(), 32u);
  for (std::size_t i = 0; i < schedule.size(); ++i) {
    EXPECT_EQ(flicker_markers[i]->sample, std::lround(schedule[i].flicker_s * 512.0)) << "trial " << i;
    EXPECT_EQ(flicker_markers[i]->code, kFlickerEventBase + schedule[i].stimulus) << "trial " << i;
  }
  // The virtual subject's own gaze-onset markers coincide with the flicker onsets.
  int gaze_onsets = 0;
  for (const auto& ev : rec.recording.events)
    if (ev.code >= reach::eeg::kGazeEventBase && ev.code < reach::eeg::kGazeEventBase + 8) ++gaze_onsets;
  EXPECT_EQ(gaze_onsets, 32);

  const TrainResult r = train_from_recording(rec);
  EXPECT_GT(r.report.cca_accuracy, 0.6);  // 4 classes: chance is 0.25
  EXPECT_GT(r.report.brightness_accuracy, 0.5);
  EXPECT_EQ(r.report.grid.size(), 44u);
  EXPECT_EQ(r.model.channel_names, rec.recording.channel_names);
}

TEST(CalibrationProtocol, SameSubjectAndSeed_GiveTheSameRecordingBitForBit) {
  auto record = [] {
    ProtocolParams p;
    p.n_blocks = 2;
    eeg::SimulatedClock clock;
    eeg::VirtualSubject subject(eeg::VirtualSubjectConfig::for_subject(5),
                                std::make_shared<eeg::ScriptedGaze>(gaze_schedule(calibration_schedule(p))), clock);
    return record_calibration(subject, clock, p).recording.data;
  };
  const Eigen::MatrixXd a = record(), b = record();
  EXPECT_TRUE((a.array() == b.array()).all());
}

// A source that delivers a few chunks, then skips samples, stalls or ends.
class BrokenSource final : public eeg::Source {
public:
  enum class Fault { gap, stall, end };
  BrokenSource(Fault f) : fault_(f) { info_ = {"broken", 512.0, {"Oz", "O1"}, "uV"}; }
  const eeg::SourceInfo& info() const override { return info_; }
  std::optional<eeg::Chunk> read(std::int64_t max_samples) override {
    if (next_ >= 2048) {
      if (fault_ == Fault::gap) next_ += 100;
      else return std::nullopt;
    }
    eeg::Chunk c;
    c.first_sample = next_;
    c.data = Eigen::MatrixXf::Zero(2, std::min<std::int64_t>(64, max_samples));
    next_ += c.n_samples();
    return c;
  }
  bool finished() const override { return fault_ == Fault::end && next_ >= 2048; }

private:
  Fault fault_;
  eeg::SourceInfo info_;
  std::int64_t next_ = 0;
};

TEST(CalibrationProtocol, BrokenSources_StopWithAnErrorNamingTheFault) {
  for (auto [fault, code] : {std::pair{BrokenSource::Fault::gap, "data.gap"}, std::pair{BrokenSource::Fault::stall, "data.stalled"},
                             std::pair{BrokenSource::Fault::end, "data.ended"}}) {
    BrokenSource src(fault);
    eeg::SimulatedClock clock;
    try {
      record_calibration(src, clock, ProtocolParams{});
      FAIL() << code << " not detected";
    } catch (const DataError& e) {
      EXPECT_EQ(e.code(), code);
      EXPECT_NE(std::string(e.what()).find("broken"), std::string::npos) << e.what();
    }
  }
}

}  // namespace

namespace {

TEST(CalibrationRecordingFile, SaveThenLoad_GivesTheSameRecordingAndTheSameModel) {
  using namespace reach;
  using namespace reach::calib;
  ProtocolParams p;
  p.n_blocks = 2;
  eeg::SimulatedClock clock;
  eeg::VirtualSubject subject(eeg::VirtualSubjectConfig::for_subject(4),
                              std::make_shared<eeg::ScriptedGaze>(gaze_schedule(calibration_schedule(p))), clock);
  const CalibrationRecording rec = record_calibration(subject, clock, p);
  const auto path = std::filesystem::temp_directory_path() / "reach-calib-recording-test";
  save_recording(rec, path);
  const CalibrationRecording back = load_recording(path.string() + ".json");
  EXPECT_TRUE((back.recording.data.array() == rec.recording.data.array()).all());  // float32 sources: exact
  EXPECT_EQ(back.recording.channel_names, rec.recording.channel_names);
  EXPECT_EQ(back.recording.srate_hz, rec.recording.srate_hz);
  ASSERT_EQ(back.recording.events.size(), rec.recording.events.size());
  for (std::size_t i = 0; i < rec.recording.events.size(); ++i) {
    EXPECT_EQ(back.recording.events[i].sample, rec.recording.events[i].sample);
    EXPECT_EQ(back.recording.events[i].code, rec.recording.events[i].code);
  }
  ASSERT_EQ(back.trials.size(), rec.trials.size());
  for (std::size_t i = 0; i < rec.trials.size(); ++i) EXPECT_EQ(back.trials[i].stimulus, rec.trials[i].stimulus);
  const TrainResult a = train_from_recording(rec), b = train_from_recording(back);
  EXPECT_EQ(a.report.cca_accuracy, b.report.cca_accuracy);
  EXPECT_EQ(a.report.brightness_accuracy, b.report.brightness_accuracy);
  EXPECT_EQ(a.model.provenance.data_digest, b.model.provenance.data_digest);

  // A truncated sample file is refused, naming the file and the sizes.
  std::filesystem::resize_file(path.string() + ".f32", 1000);
  try {
    load_recording(path);
    FAIL() << "truncated recording accepted";
  } catch (const DataError& e) {
    EXPECT_EQ(e.code(), "data.truncated");
    EXPECT_NE(std::string(e.what()).find("reach-calib-recording-test.f32"), std::string::npos) << e.what();
  }
  std::filesystem::remove(path.string() + ".f32");
  std::filesystem::remove(path.string() + ".json");
  EXPECT_THROW(load_recording(path), DataError);
}

// Found by fuzz_recording: n_samples x channels x 4 overflowed int64, so a hostile n_samples
// (2^62 + 4 with one channel: 16 bytes after wrapping) passed the size check against a 16-byte
// file and asked Eigen for 2^62 floats. It must be data.truncated.
TEST(CalibrationRecordingFile, SampleCountOverflowingTheSizeCheck_IsTruncatedNotAnAllocation) {
  using namespace reach;
  using namespace reach::calib;
  const auto dir = std::filesystem::temp_directory_path() / "reach-calib-recording-overflow";
  std::filesystem::create_directories(dir);
  {
    std::ofstream bin(dir / "r.f32", std::ios::binary);
    const float x[4] = {1, 2, 3, 4};
    bin.write(reinterpret_cast<const char*>(x), sizeof x);
  }
  const nlohmann::json meta = {
      {"format_version", 1}, {"srate_hz", 512.0}, {"channel_names", {"Oz"}},
      {"n_samples", (std::int64_t{1} << 62) + 4}, {"samples_file", "r.f32"}, {"trials", nlohmann::json::array()},
      {"events", nlohmann::json::array()},
      {"protocol", {{"n_blocks", 2}, {"n_stimuli", 4}, {"cue_s", 2.0}, {"flicker_s", 7.0}, {"rest_s", 1.0},
                    {"lead_in_s", 1.0}, {"latency_s", 0.14}, {"seed", 1}}}};
  std::ofstream(dir / "r.json") << meta.dump();
  try {
    load_recording(dir / "r.json");
    ADD_FAILURE() << "accepted";
  } catch (const DataError& e) {
    EXPECT_EQ(e.code(), "data.truncated") << e.what();
  }
  // And a count that is not an integer is refused, not truncated into one.
  nlohmann::json half = meta;
  half["n_samples"] = 4.5;
  std::ofstream(dir / "r.json") << half.dump();
  EXPECT_THROW(load_recording(dir / "r.json"), DataError);
  std::filesystem::remove_all(dir);
}

}  // namespace
