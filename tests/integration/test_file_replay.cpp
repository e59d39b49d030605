// File replay of the shared recording gives exactly the samples and events of reading it.
#include <gtest/gtest.h>

#include <bit>
#include <cstring>
#include <fstream>

#include "reach/eeg/exo_dataset.hpp"
#include "reach/eeg/file_replay.hpp"
#include "test_data.hpp"

using namespace reach::eeg;

namespace {

// The session's .f32 read byte for byte: (n_channels, n_samples), sample-major on disk.
Eigen::MatrixXf raw_f32(const ExoSession& s) {
  static_assert(std::endian::native == std::endian::little, "the data set is little-endian");
  std::ifstream in(s.file, std::ios::binary);
  std::vector<float> v(static_cast<std::size_t>(s.n_samples * s.n_channels));
  in.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(v.size() * sizeof(float)));
  EXPECT_TRUE(in.good()) << s.file;
  return Eigen::Map<Eigen::MatrixXf>(v.data(), s.n_channels, s.n_samples);
}

}  // namespace

TEST(FileReplayData, ExoSession_StreamedSamplesAndEventsEqualTheFile) {
  REACH_REQUIRE_EXO_DATASET();
  const ExoDataset ds = ExoDataset::open(reach::testing::exo_dataset_dir());
  const ExoSession& session = ds.sessions().front();
  const Recording rec = ds.load(session);
  SimulatedClock clock;
  FileReplaySource src(rec, clock, ReplayOptions{0.0, false, 32});
  SourceReader reader(src, clock);
  EXPECT_EQ(src.info().channel_names, ExoDataset::channel_names());
  EXPECT_EQ(src.info().srate_hz, 256.0);

  Eigen::MatrixXf streamed(rec.n_channels(), rec.n_samples());
  std::vector<Event> events;
  std::int64_t at = 0;
  while (!src.finished() || reader.ring().size_samples() > 0) {
    reader.pump();
    Pulled p = reader.pull();
    for (const auto& s : p.issues) ADD_FAILURE() << s.message;
    for (auto& c : p.chunks) {
      ASSERT_EQ(c.first_sample, at);
      streamed.middleCols(at, c.n_samples()) = c.data;
      at += c.n_samples();
      for (auto& e : c.events) events.push_back(e);
    }
  }
  ASSERT_EQ(at, rec.n_samples());
  const Eigen::MatrixXf raw = raw_f32(session);
  EXPECT_EQ(std::memcmp(streamed.data(), raw.data(), sizeof(float) * static_cast<std::size_t>(raw.size())), 0);
  ASSERT_EQ(events.size(), rec.events.size());
  for (std::size_t i = 0; i < events.size(); ++i) {
    EXPECT_EQ(events[i].sample, rec.events[i].sample);
    EXPECT_EQ(events[i].code, rec.events[i].code);
    EXPECT_EQ(events[i].label, rec.events[i].label);
  }
  EXPECT_EQ(reader.pull().issues.size(), 1u);  // ended
}

TEST(FileReplayData, ExoSession_RealPaceLoop_SecondPassRepeatsTheFirst) {
  REACH_REQUIRE_EXO_DATASET();
  const ExoDataset ds = ExoDataset::open(reach::testing::exo_dataset_dir());
  Recording rec = ds.load(ds.sessions().front());
  const std::int64_t keep = 2560;  // the first 10 s, looped
  rec.data = rec.data.leftCols(keep).eval();
  std::erase_if(rec.events, [&](const Event& e) { return e.sample >= keep; });
  SimulatedClock clock;
  FileReplaySource src(rec, clock, ReplayOptions{1.0, true, 32});
  SourceReader reader(src, clock);
  Eigen::MatrixXf out(rec.n_channels(), 2 * keep);
  std::int64_t at = 0;
  while (at < 2 * keep) {
    clock.advance(0.5);
    reader.pump();
    Pulled p = reader.pull();
    EXPECT_TRUE(p.issues.empty());
    for (auto& c : p.chunks) {
      const std::int64_t n = std::min(c.n_samples(), 2 * keep - at);
      out.middleCols(at, n) = c.data.leftCols(n);
      at += n;
    }
  }
  EXPECT_EQ(clock.now_s(), 20.0);  // real pace: 2 × 10 s
  EXPECT_TRUE(out.leftCols(keep) == rec.data.cast<float>());
  EXPECT_TRUE(out.rightCols(keep) == rec.data.cast<float>());
}
