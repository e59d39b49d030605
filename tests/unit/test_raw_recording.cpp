// The server's own recording layout written as it runs: samples and events appended, flushed,
// finished at close; a run killed before close is recovered up to its last flushed sample.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "reach/core/errors.hpp"
#include "reach/eeg/raw_recording.hpp"
#include "test_util.hpp"

namespace {

namespace fs = std::filesystem;
using namespace reach::eeg;

SourceInfo info() { return {"test-source", 512.0, {"O1", "Oz", "O2"}, "uV"}; }

Chunk chunk(std::int64_t first, std::int64_t n) {
  Chunk c;
  c.first_sample = first;
  c.data.resize(3, n);
  for (Eigen::Index s = 0; s < n; ++s)
    for (Eigen::Index ch = 0; ch < 3; ++ch) c.data(ch, s) = static_cast<float>(ch + 0.001 * (first + s));
  return c;
}

nlohmann::json read_json(const fs::path& p) { return nlohmann::json::parse(std::ifstream(p)); }

TEST(RawRecordingWriter, AppendedChunksAndEvents_ReadBackAsOneRecording) {
  const reach::testing::TempDir dir("reach_raw");
  {
    RawRecordingWriter w(dir / "s.json", info(), {{"session_id", 7}});
    EXPECT_EQ(read_json(dir / "s.json")["status"], "recording");
    Chunk a = chunk(100, 64);
    a.events.push_back({110, 0x1002, 0, "gaze:right_high"});
    w.append(a);
    w.add_event({w.end_sample(), 0x3010, 0, "trial 0 start"});
    w.append(chunk(164, 64));
    w.close({{"ended", "finished"}});
  }
  nlohmann::json meta;
  const Recording r = load_raw(dir / "s.json", &meta);
  EXPECT_EQ(meta["status"], "complete");
  EXPECT_EQ(meta["session_id"], 7);
  EXPECT_EQ(meta["ended"], "finished");
  EXPECT_EQ(r.n_samples(), 128);
  EXPECT_EQ(r.channel_names, info().channel_names);
  EXPECT_FLOAT_EQ(static_cast<float>(r.data(2, 127)), static_cast<float>(2 + 0.001 * 227));
  ASSERT_EQ(r.events.size(), 2u);  // file samples: stream index − the first chunk's first sample
  EXPECT_EQ(r.events[0].sample, 10);
  EXPECT_EQ(r.events[0].label, "gaze:right_high");
  EXPECT_EQ(r.events[1].sample, 64);
  EXPECT_EQ(r.events[1].code, 0x3010);
}

TEST(RawRecordingWriter, Gaps_AreZerosWithAMarker_RepeatsAreWrittenOnce) {
  const reach::testing::TempDir dir("reach_raw_gap");
  RawRecordingWriter w(dir / "g", info());
  w.append(chunk(0, 10));
  w.append(chunk(15, 10));  // 5 samples missing
  w.append(chunk(20, 10));  // 5 of these again
  w.close();
  const Recording r = load_raw(dir / "g.json");
  ASSERT_EQ(r.n_samples(), 30);
  EXPECT_EQ(r.data(1, 12), 0.0);
  EXPECT_FLOAT_EQ(static_cast<float>(r.data(1, 26)), static_cast<float>(1 + 0.001 * 26));
  ASSERT_EQ(r.events.size(), 1u);
  EXPECT_EQ(r.events[0].code, kGapEvent);
  EXPECT_EQ(r.events[0].sample, 10);
  EXPECT_EQ(r.events[0].duration_samples, 5);
}

TEST(RawRecordingWriter, KilledBeforeClose_IsRecoveredUpToTheLastFlush) {
  const reach::testing::TempDir dir("reach_raw_crash");
  const fs::path crashed = dir / "crashed";
  fs::create_directories(crashed);
  {
    RawRecordingWriter w(dir / "k", info(), {}, 0.25);  // flushed every 128 samples
    for (int i = 0; i < 10; ++i) {
      w.append(chunk(32 * i, 32));
      w.add_event({w.end_sample(), 0x3020 + i % 4, 0, "decision"});
    }
    // What a SIGKILL now would leave on disk.
    for (const char* f : {"k.json", "k.f32", "k.events.jsonl"}) fs::copy_file(dir / f, crashed / f);
  }
  // A torn last sample and a torn last event line, as a kill in the middle of a write leaves.
  {
    std::ofstream(crashed / "k.f32", std::ios::app | std::ios::binary) << "ab";
    std::ofstream(crashed / "k.events.jsonl", std::ios::app) << "{\"sample\": 3";
  }
  // Still "recording": readable as far as it got.
  EXPECT_GE(load_raw(crashed / "k.json").n_samples(), 256);
  ASSERT_TRUE(recover_raw(crashed / "k.json"));
  EXPECT_FALSE(recover_raw(crashed / "k.json"));  // once
  nlohmann::json meta;
  const Recording r = load_raw(crashed / "k.json", &meta);
  EXPECT_EQ(meta["status"], "complete");
  EXPECT_EQ(meta["recovered"], true);
  EXPECT_GE(r.n_samples(), 256);  // every flush made it; the last 64 samples may not have
  EXPECT_LE(r.n_samples(), 320);
  EXPECT_GE(r.events.size(), 7u);  // the events added before the last flush
  for (const auto& e : r.events) EXPECT_LT(e.sample, r.n_samples() + 1);
}

TEST(RecordedSource, EveryChunkRead_IsWritten) {
  const reach::testing::TempDir dir("reach_raw_tee");
  class Counting final : public Source {
  public:
    const SourceInfo& info() const override { return info_; }
    std::optional<Chunk> read(std::int64_t n) override {
      auto c = chunk(next_, n);
      next_ += n;
      return c;
    }
    bool finished() const override { return false; }

  private:
    SourceInfo info_ = ::info();
    std::int64_t next_ = 0;
  } counting;
  RawRecordingWriter w(dir / "t", counting.info());
  RecordedSource tee(counting, w);
  for (int i = 0; i < 4; ++i) tee.read(50);
  w.close();
  EXPECT_EQ(load_raw(dir / "t").n_samples(), 200);
}

TEST(RawRecordingWriter, UnwritablePlace_IsAnErrorNamingIt) {
  try {
    RawRecordingWriter w("/nonexistent/dir/r", info());
    FAIL();
  } catch (const reach::DataError& e) {
    EXPECT_EQ(e.code(), "data.write_failed");
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/r.f32"), std::string::npos) << e.what();
  }
}

}  // namespace
