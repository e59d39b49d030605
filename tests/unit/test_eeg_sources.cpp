// The source interface: clocks, the bounded ring, the reader's gap/stall/lag/overflow reports,
// and file replay of an in-memory recording.
#include <gtest/gtest.h>

#include <deque>
#include <limits>
#include <thread>

#include "reach/core/errors.hpp"
#include "reach/eeg/eeg_stream.hpp"
#include "reach/eeg/file_replay.hpp"
#include "reach/eeg/network_input.hpp"
#include "reach/eeg/source.hpp"

using namespace reach::eeg;

namespace {

// A source that delivers exactly the chunks a test queues.
class ScriptedSource final : public Source {
public:
  explicit ScriptedSource(int n_channels = 2) {
    info_.name = "scripted";
    info_.srate_hz = 100.0;
    for (int c = 0; c < n_channels; ++c) info_.channel_names.push_back(std::string("ch").append(std::to_string(c)));
  }
  const SourceInfo& info() const override { return info_; }
  std::optional<Chunk> read(std::int64_t max_samples) override {
    if (queue_.empty() || queue_.front().n_samples() > max_samples) return std::nullopt;
    Chunk c = std::move(queue_.front());
    queue_.pop_front();
    return c;
  }
  bool finished() const override { return done_ && queue_.empty(); }

  void add(std::int64_t first, std::int64_t n, double ts = 0.0, int rows = 2) {
    queue_.push_back(make_chunk(first, n, ts, rows));
  }
  void finish() { done_ = true; }

  static Chunk make_chunk(std::int64_t first, std::int64_t n, double ts = 0.0, int rows = 2) {
    Chunk c;
    c.first_sample = first;
    c.timestamp_s = ts;
    c.data.resize(rows, n);
    for (std::int64_t i = 0; i < n; ++i)
      for (int r = 0; r < rows; ++r) c.data(r, i) = static_cast<float>(first + i + 1000 * r);
    return c;
  }

private:
  SourceInfo info_;
  std::deque<Chunk> queue_;
  bool done_ = false;
};

std::vector<StreamIssueKind> kinds(const Pulled& p) {
  std::vector<StreamIssueKind> k;
  for (const auto& s : p.issues) k.push_back(s.kind);
  return k;
}

Recording ramp_recording(int n_channels, std::int64_t n_samples, double srate) {
  Recording r;
  r.srate_hz = srate;
  for (int c = 0; c < n_channels; ++c) r.channel_names.push_back(std::string(1, 'c').append(std::to_string(c)));
  r.data.resize(n_channels, n_samples);
  for (std::int64_t i = 0; i < n_samples; ++i)
    for (int c = 0; c < n_channels; ++c) r.data(c, i) = static_cast<double>(i) + 0.25 * c;
  return r;
}

}  // namespace

// ---- clocks ----------------------------------------------------------------------------------
TEST(Clock, Simulated_StandsStillAndSleepUntilJumpsForwardOnly) {
  SimulatedClock clock(2.0);
  EXPECT_EQ(clock.now_s(), 2.0);
  clock.sleep_until(5.0);
  EXPECT_EQ(clock.now_s(), 5.0);
  clock.sleep_until(1.0);  // never backwards
  EXPECT_EQ(clock.now_s(), 5.0);
  clock.advance(0.5);
  EXPECT_EQ(clock.now_s(), 5.5);
}

TEST(Clock, Simulated_NegativeAdvance_IsInvalidArgumentNamingDt) {
  SimulatedClock clock;
  try {
    clock.advance(-1.0);
    FAIL();
  } catch (const reach::InvalidArgument& e) {
    EXPECT_EQ(e.param(), "dt_s");
  }
}

TEST(Clock, Steady_IsMonotonicAndSleeps) {
  SteadyClock clock;
  const double a = clock.now_s();
  clock.sleep_until(a + 0.01);
  EXPECT_GE(clock.now_s(), a + 0.01);
}

// ---- ring ------------------------------------------------------------------------------------
TEST(ChunkRing, Overflow_DropsOldestAndReportsTheDroppedSamples) {
  ChunkRing ring(100);
  ring.push(ScriptedSource::make_chunk(0, 40), 0.0);
  ring.push(ScriptedSource::make_chunk(40, 40), 0.0);
  EXPECT_TRUE(ring.take_issues().empty());
  ring.push(ScriptedSource::make_chunk(80, 40), 1.5);
  EXPECT_EQ(ring.size_samples(), 80);
  EXPECT_LE(ring.size_samples(), ring.capacity_samples());
  const auto issues = ring.take_issues();
  ASSERT_EQ(issues.size(), 1u);
  EXPECT_EQ(issues[0].kind, StreamIssueKind::overflow);
  EXPECT_EQ(issues[0].n_samples, 40);
  EXPECT_EQ(issues[0].got_sample, 0);
  EXPECT_EQ(issues[0].at_s, 1.5);
  EXPECT_EQ(ring.dropped_samples_total(), 40);
  EXPECT_EQ(ring.pop()->first_sample, 40);
}

TEST(ChunkRing, ChunkLargerThanCapacity_KeepsItsNewestSamples) {
  ChunkRing ring(100);
  Chunk c = ScriptedSource::make_chunk(0, 150);
  c.events.push_back(Event{10, 1, 0, "early"});
  c.events.push_back(Event{120, 2, 0, "late"});
  ring.push(std::move(c), 0.0);
  const auto issues = ring.take_issues();
  ASSERT_EQ(issues.size(), 1u);
  EXPECT_EQ(issues[0].n_samples, 50);
  auto kept = ring.pop();
  ASSERT_TRUE(kept);
  EXPECT_EQ(kept->first_sample, 50);
  EXPECT_EQ(kept->n_samples(), 100);
  EXPECT_EQ(kept->data(0, 0), 50.0f);
  ASSERT_EQ(kept->events.size(), 1u);
  EXPECT_EQ(kept->events[0].label, "late");
}

TEST(ChunkRing, ZeroCapacity_IsInvalidArgument) {
  EXPECT_THROW(ChunkRing(0), reach::InvalidArgument);
}

TEST(ChunkRing, ProducerThreadAndConsumer_EverySampleArrivesInOrder) {
  SimulatedClock clock;
  ScriptedSource src;
  SourceReader reader(src, clock, ReaderLimits{1 << 16, 512, 1.0, 1.0});
  std::thread producer([&] {
    for (int i = 0; i < 2000; ++i) reader.ring().push(ScriptedSource::make_chunk(i * 8, 8), 0.0);
  });
  std::int64_t got = 0;
  std::vector<StreamIssue> issues;
  while (got < 16000) {
    Pulled p = reader.pull();
    for (auto& s : p.issues)
      if (s.kind != StreamIssueKind::stall) issues.push_back(s);
    for (const auto& c : p.chunks) {
      EXPECT_EQ(c.first_sample, got);
      got += c.n_samples();
    }
  }
  producer.join();
  EXPECT_TRUE(issues.empty());
}

// ---- reader ----------------------------------------------------------------------------------
TEST(SourceReader, Continuous_NoIssues) {
  SimulatedClock clock;
  ScriptedSource src;
  src.add(0, 32);
  src.add(32, 32);
  SourceReader reader(src, clock);
  EXPECT_EQ(reader.pump(), 64);
  const Pulled p = reader.pull();
  EXPECT_EQ(p.n_samples(), 64);
  EXPECT_TRUE(p.issues.empty());
  EXPECT_EQ(reader.next_expected_sample(), 64);
}

TEST(SourceReader, GapInSampleIndices_ReportedWithMissingCount) {
  SimulatedClock clock;
  ScriptedSource src;
  src.add(0, 32);
  src.add(40, 32);
  SourceReader reader(src, clock);
  reader.pump();
  const Pulled p = reader.pull();
  ASSERT_EQ(kinds(p), std::vector<StreamIssueKind>{StreamIssueKind::gap});
  EXPECT_EQ(p.issues[0].expected_sample, 32);
  EXPECT_EQ(p.issues[0].got_sample, 40);
  EXPECT_EQ(p.issues[0].n_samples, 8);
  EXPECT_NE(p.issues[0].message.find("scripted"), std::string::npos);
  EXPECT_EQ(p.chunks.size(), 2u);  // the data is kept, the hole is reported
}

TEST(SourceReader, RepeatedSamples_ReportedAsRewind) {
  SimulatedClock clock;
  ScriptedSource src;
  src.add(0, 32);
  src.add(16, 32);
  SourceReader reader(src, clock);
  reader.pump();
  const Pulled p = reader.pull();
  ASSERT_EQ(kinds(p), std::vector<StreamIssueKind>{StreamIssueKind::rewind});
  EXPECT_EQ(p.issues[0].n_samples, 16);
}

TEST(SourceReader, NoDataLongerThanLimit_StallOnceThenResumed) {
  SimulatedClock clock;
  ScriptedSource src;
  src.add(0, 32);
  SourceReader reader(src, clock, ReaderLimits{4096, 512, 1.0, 10.0});
  reader.pump();
  EXPECT_TRUE(reader.pull().issues.empty());
  clock.advance(0.9);
  EXPECT_TRUE(reader.pull().issues.empty());
  clock.advance(0.2);
  Pulled p = reader.pull();
  ASSERT_EQ(kinds(p), std::vector<StreamIssueKind>{StreamIssueKind::stall});
  EXPECT_NEAR(p.issues[0].silent_s, 1.1, 1e-9);
  EXPECT_EQ(p.issues[0].expected_sample, 32);
  clock.advance(1.0);
  EXPECT_TRUE(reader.pull().issues.empty());  // reported once
  src.add(32, 32, clock.now_s());
  reader.pump();
  p = reader.pull();
  ASSERT_EQ(kinds(p), std::vector<StreamIssueKind>{StreamIssueKind::resumed});
  EXPECT_NEAR(p.issues[0].silent_s, 2.1, 1e-9);
}

TEST(SourceReader, OldData_ReportedAsLagging) {
  SimulatedClock clock(10.0);
  ScriptedSource src;
  SourceReader reader(src, clock, ReaderLimits{4096, 512, 5.0, 1.0});
  src.add(0, 32, 8.0);  // acquired 2 s ago
  reader.pump();
  const Pulled p = reader.pull();
  ASSERT_EQ(kinds(p), std::vector<StreamIssueKind>{StreamIssueKind::lagging});
  EXPECT_NEAR(p.issues[0].lag_s, 2.0, 1e-9);
}

TEST(SourceReader, OverflowOfPushedData_EachDropReportedThenTheGap) {
  SimulatedClock clock;
  ScriptedSource src;
  SourceReader reader(src, clock, ReaderLimits{64, 64, 1.0, 1.0});
  reader.ring().push(ScriptedSource::make_chunk(0, 32), 0.0);
  EXPECT_EQ(reader.pull().n_samples(), 32);
  for (int i = 1; i <= 4; ++i) reader.ring().push(ScriptedSource::make_chunk(32 * i, 32), 0.0);
  const Pulled p = reader.pull();
  // each push that did not fit dropped the oldest chunk; the reader then sees the hole
  EXPECT_EQ(kinds(p), (std::vector<StreamIssueKind>{StreamIssueKind::overflow, StreamIssueKind::overflow,
                                                    StreamIssueKind::gap}));
  EXPECT_EQ(p.issues[0].n_samples, 32);
  EXPECT_EQ(p.issues[0].got_sample, 32);
  EXPECT_EQ(p.issues[1].got_sample, 64);
  EXPECT_EQ(p.issues[2].n_samples, 64);
  EXPECT_EQ(p.issues[2].expected_sample, 32);
  EXPECT_EQ(p.issues[2].got_sample, 96);
  EXPECT_EQ(p.n_samples(), 64);
  EXPECT_EQ(reader.ring().dropped_samples_total(), 64);
}

TEST(SourceReader, FinishedSource_EndedReportedOnce) {
  SimulatedClock clock;
  ScriptedSource src;
  src.add(0, 10);
  src.finish();
  SourceReader reader(src, clock);
  reader.pump();
  EXPECT_TRUE(reader.pull().issues.empty());
  EXPECT_EQ(kinds(reader.pull()), std::vector<StreamIssueKind>{StreamIssueKind::ended});
  clock.advance(5.0);
  EXPECT_TRUE(reader.pull().issues.empty());  // ended, not stalled
}

TEST(SourceReader, WrongChannelCount_IsDataErrorBadShape) {
  SimulatedClock clock;
  ScriptedSource src(2);
  src.add(0, 8, 0.0, 3);
  SourceReader reader(src, clock);
  try {
    reader.pump();
    FAIL();
  } catch (const reach::DataError& e) {
    EXPECT_EQ(e.code(), "data.bad_shape");
  }
}

TEST(SourceReader, PullSource_NeverReadPastFreeSpace) {
  SimulatedClock clock;
  FileReplaySource src(ramp_recording(2, 1000, 100.0), clock, ReplayOptions{0.0, false, 32});
  SourceReader reader(src, clock, ReaderLimits{256, 512, 1.0, 1.0});
  EXPECT_LE(reader.pump(), 256);
  EXPECT_EQ(reader.pump(), 0);  // full: the source waits
  std::int64_t total = 0;
  for (int i = 0; i < 100 && !src.finished(); ++i) {
    reader.pump();
    const Pulled p = reader.pull();
    EXPECT_TRUE(p.issues.empty());
    total += p.n_samples();
  }
  total += reader.pull().n_samples();
  EXPECT_EQ(total, 1000);
  EXPECT_EQ(reader.ring().dropped_samples_total(), 0);
}

// ---- file replay (in memory) -----------------------------------------------------------------
TEST(FileReplay, RealPace_DeliversWhatTheClockAllowsInBlocks) {
  SimulatedClock clock;
  FileReplaySource src(ramp_recording(3, 1000, 100.0), clock, ReplayOptions{1.0, false, 10});
  EXPECT_FALSE(src.read(1000));
  clock.advance(0.255);  // 25 samples acquired: two whole blocks
  auto c = src.read(1000);
  ASSERT_TRUE(c);
  EXPECT_EQ(c->first_sample, 0);
  EXPECT_EQ(c->n_samples(), 20);
  EXPECT_NEAR(c->timestamp_s, 0.2, 1e-12);
  EXPECT_FALSE(src.read(1000));
  clock.advance(0.1);
  c = src.read(1000);
  ASSERT_TRUE(c);
  EXPECT_EQ(c->first_sample, 20);
  EXPECT_EQ(c->data(2, 0), 20.5f);
}

TEST(FileReplay, FasterThanRealTime_ScalesThePace) {
  SimulatedClock clock;
  FileReplaySource src(ramp_recording(1, 1000, 100.0), clock, ReplayOptions{4.0, false, 1});
  clock.advance(1.0);
  std::int64_t n = 0;
  while (auto c = src.read(1000)) n += c->n_samples();
  EXPECT_EQ(n, 400);
}

TEST(FileReplay, Loop_IndicesAndEventsContinueAcrossPasses) {
  SimulatedClock clock;
  Recording rec = ramp_recording(1, 50, 100.0);
  rec.events = {Event{5, 7, 0, "a"}, Event{50, 9, 0, "stop"}};
  FileReplaySource src(std::move(rec), clock, ReplayOptions{0.0, true, 16});
  std::vector<Event> events;
  std::int64_t expected = 0;
  for (int i = 0; i < 12; ++i) {
    auto c = src.read(16);
    ASSERT_TRUE(c);
    EXPECT_EQ(c->first_sample, expected);
    expected = c->end_sample();
    const std::int64_t pos = c->first_sample % 50;
    EXPECT_EQ(c->data(0, 0), static_cast<float>(pos));
    for (auto& e : c->events) events.push_back(e);
  }
  EXPECT_FALSE(src.finished());
  ASSERT_GE(events.size(), 4u);
  EXPECT_EQ(events[0].sample, 5);
  EXPECT_EQ(events[1].sample, 50);
  EXPECT_EQ(events[1].label, "stop");
  EXPECT_EQ(events[2].sample, 55);
  EXPECT_EQ(events[3].sample, 100);
}

TEST(FileReplay, NoLoop_FinishesAndReaderReportsEnded) {
  SimulatedClock clock;
  FileReplaySource src(ramp_recording(2, 100, 100.0), clock, ReplayOptions{0.0, false, 32});
  SourceReader reader(src, clock);
  reader.pump();
  EXPECT_EQ(reader.pull().n_samples(), 100);
  EXPECT_TRUE(src.finished());
  EXPECT_EQ(kinds(reader.pull()), std::vector<StreamIssueKind>{StreamIssueKind::ended});
}

TEST(FileReplay, BadOptions_AreInvalidArgumentNamingTheParameter) {
  SimulatedClock clock;
  try {
    FileReplaySource(ramp_recording(1, 10, 100.0), clock, ReplayOptions{-1.0, false, 32});
    FAIL();
  } catch (const reach::InvalidArgument& e) {
    EXPECT_EQ(e.param(), "speed");
  }
  try {
    FileReplaySource(ramp_recording(1, 0, 100.0), clock, ReplayOptions{});
    FAIL();
  } catch (const reach::InvalidArgument& e) {
    EXPECT_EQ(e.param(), "recording");
  }
}

// ---- live network input: the wire format (proto/eeg-stream.md) -------------------------------
namespace {

namespace es = reach::eeg::stream;

es::Frame small_frame() {
  es::Frame f;
  f.stream_id = 1;
  f.first_sample = 64;
  f.n_channels = 2;
  f.n_samples = 1;
  f.samples = {1.5f, -2.0f};
  return f;
}

std::vector<std::byte> bytes_of(std::initializer_list<int> v) {
  std::vector<std::byte> out;
  for (int b : v) out.push_back(static_cast<std::byte>(b));
  return out;
}

}  // namespace

TEST(EegStreamFrame, DocumentedExample_ParsesToItsFields) {
  const auto bytes = bytes_of({0x52, 0x53, 0x45, 0x31, 0x01, 0x00, 0x18, 0x00, 0x01, 0x00, 0x00, 0x00,
                               0x40, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x02, 0x00, 0x01, 0x00,
                               0x00, 0x00, 0xc0, 0x3f, 0x00, 0x00, 0x00, 0xc0});
  EXPECT_EQ(es::encode_frame(small_frame()), bytes);
  const auto p = es::parse_frame(bytes);
  ASSERT_TRUE(p.ok()) << p.status.message;
  EXPECT_EQ(p.value.stream_id, 1u);
  EXPECT_EQ(p.value.first_sample, 64);
  EXPECT_EQ(p.value.n_channels, 2);
  EXPECT_EQ(p.value.samples, (std::vector<float>{1.5f, -2.0f}));
}

TEST(EegStreamFrame, Interleaved_BecomesChannelsBySamplesChunk) {
  es::Frame f = small_frame();
  f.n_samples = 3;
  f.samples = {0, 10, 1, 11, 2, 12};  // s0c0 s0c1 s1c0 …
  const auto p = es::parse_frame(es::encode_frame(f));
  ASSERT_TRUE(p.ok());
  const Chunk c = es::to_chunk(p.value, 4.0);
  EXPECT_EQ(c.data.rows(), 2);
  EXPECT_EQ(c.data.cols(), 3);
  EXPECT_EQ(c.data(1, 2), 12.0f);
  EXPECT_EQ(c.data(0, 1), 1.0f);
  EXPECT_EQ(c.first_sample, 64);
}

TEST(EegStreamFrame, EveryTruncation_IsTruncatedNeverACrash) {
  const auto full = es::encode_frame(small_frame());
  for (std::size_t n = 0; n < full.size(); ++n) {
    const auto p = es::parse_frame(std::span(full.data(), n));
    EXPECT_EQ(p.status.code, "stream.truncated") << n;
  }
  auto longer = full;
  longer.push_back(std::byte{0});
  EXPECT_EQ(es::parse_frame(longer).status.code, "stream.size_mismatch");
}

TEST(EegStreamFrame, BadHeaderFields_EachNamedByItsCode) {
  const auto base = es::encode_frame(small_frame());
  auto with = [&](std::size_t at, int value) {
    auto b = base;
    b[at] = static_cast<std::byte>(value);
    return es::parse_frame(b).status.code;
  };
  EXPECT_EQ(with(0, 'X'), "stream.bad_magic");
  EXPECT_EQ(with(4, 2), "stream.bad_version");
  EXPECT_EQ(with(6, 23), "stream.bad_header");
  EXPECT_EQ(with(20, 0), "stream.bad_header");  // zero channels
  EXPECT_EQ(with(19, 0x80), "stream.bad_header");  // first_sample ≥ 2^63
  auto nan = small_frame();
  nan.samples[1] = std::numeric_limits<float>::quiet_NaN();
  const auto p = es::parse_frame(es::encode_frame(nan));
  EXPECT_EQ(p.status.code, "stream.non_finite");
  EXPECT_NE(p.status.message.find("channel 1"), std::string::npos);
  es::Limits tight;
  tight.max_samples_per_frame = 2;
  auto big = small_frame();
  big.n_samples = 3;
  big.samples.assign(6, 0.0f);
  EXPECT_EQ(es::parse_frame(es::encode_frame(big), tight).status.code, "stream.bad_header");
}

TEST(EegStreamFrame, RandomBytesAndBitFlips_AlwaysAValueNeverACrash) {
  std::uint64_t s = 12345;
  auto next = [&] {
    s ^= s << 13;
    s ^= s >> 7;
    s ^= s << 17;
    return s;
  };
  es::Frame f = small_frame();
  f.n_samples = 8;
  f.samples.assign(16, 0.25f);
  const auto valid = es::encode_frame(f);
  int ok = 0;
  for (int i = 0; i < 20000; ++i) {
    std::vector<std::byte> b;
    if (i % 2 == 0) {
      b.resize(next() % 200);
      for (auto& x : b) x = static_cast<std::byte>(next() & 0xFF);
    } else {
      b = valid;
      b[next() % b.size()] ^= static_cast<std::byte>(1u << (next() % 8));
    }
    const auto p = es::parse_frame(b);
    if (p.ok()) {
      ++ok;
      EXPECT_EQ(p.value.samples.size(), static_cast<std::size_t>(p.value.n_channels * p.value.n_samples));
      EXPECT_EQ(b.size(), es::kHeaderBytes + 4 * p.value.samples.size());
    } else {
      EXPECT_EQ(p.status.code.rfind("stream.", 0), 0u);
      EXPECT_FALSE(p.status.message.empty());
    }
  }
  EXPECT_GT(ok, 0);  // flips in the samples or the stream id still parse
}

TEST(EegStreamHello, Valid_RoundTripsAndChecksFrames) {
  es::Hello h;
  h.stream_id = 1;
  h.srate_hz = 512;
  h.channel_names = {"Oz", "O1"};
  const auto p = es::parse_hello(es::encode_hello(h));
  ASSERT_TRUE(p.ok()) << p.status.message;
  EXPECT_EQ(p.value.srate_hz, 512.0);
  EXPECT_EQ(p.value.channel_names, h.channel_names);
  EXPECT_TRUE(es::check_frame(p.value, small_frame()).ok());
  es::Frame other = small_frame();
  other.stream_id = 2;
  EXPECT_EQ(es::check_frame(p.value, other).code, "stream.unknown_stream");
  other = small_frame();
  other.n_channels = 1;
  other.samples = {1.0f};
  EXPECT_EQ(es::check_frame(p.value, other).code, "stream.channel_count");
}

TEST(EegStreamHello, Malformed_IsBadHelloNamingTheField) {
  const auto code = [](std::string_view j) { return es::parse_hello(j).status; };
  EXPECT_EQ(code("not json").code, "stream.bad_hello");
  EXPECT_EQ(code("[1,2]").code, "stream.bad_hello");
  EXPECT_NE(code(R"({"type":"eeg.hello","stream_id":1,"channel_names":["a"]})").message.find("srate_hz"),
            std::string::npos);
  EXPECT_NE(code(R"({"type":"eeg.hello","stream_id":1,"srate_hz":0,"channel_names":["a"]})").message.find("srate_hz"),
            std::string::npos);
  EXPECT_NE(code(R"({"type":"eeg.hello","stream_id":1,"srate_hz":512,"channel_names":["a","a"]})").message.find("repeats"),
            std::string::npos);
  EXPECT_EQ(code(R"({"type":"eeg.hello","stream_id":-1,"srate_hz":512,"channel_names":["a"]})").code, "stream.bad_hello");
  EXPECT_EQ(code(std::string(100, '[') + std::string(100, ']')).code, "stream.bad_hello");
  EXPECT_EQ(code(std::string(70000, ' ')).code, "stream.too_large");
}

TEST(EegStreamHello, RateChangeMidStream_Rejected) {
  es::Hello a;
  a.srate_hz = 512;
  a.channel_names = {"Oz"};
  es::Hello b = a;
  EXPECT_TRUE(es::check_rehello(a, b).ok());
  b.srate_hz = 256;
  EXPECT_EQ(es::check_rehello(a, b).code, "stream.rate_change");
  b = a;
  b.channel_names = {"O1"};
  EXPECT_EQ(es::check_rehello(a, b).code, "stream.channel_change");
}

// ---- live network input: the push source ------------------------------------------------------
namespace {
std::string hello_json(double srate = 512, std::vector<std::string> names = {"Oz", "O1"}) {
  es::Hello h;
  h.stream_id = 1;
  h.srate_hz = srate;
  h.channel_names = std::move(names);
  return es::encode_hello(h);
}
es::Frame frame_at(std::int64_t first, int n = 32, int channels = 2) {
  es::Frame f;
  f.stream_id = 1;
  f.first_sample = first;
  f.n_channels = channels;
  f.n_samples = n;
  f.samples.assign(static_cast<std::size_t>(n * channels), 1.0f);
  return f;
}
}  // namespace

TEST(NetworkInput, HelloThenFrames_ReachTheReaderContinuously) {
  SimulatedClock clock;
  NetworkInput net;
  SourceReader reader(net, clock);
  ASSERT_TRUE(net.on_text(hello_json()).ok());
  EXPECT_EQ(net.info().srate_hz, 512.0);
  EXPECT_EQ(net.info().channel_names, (std::vector<std::string>{"Oz", "O1"}));
  for (int i = 0; i < 4; ++i)
    EXPECT_TRUE(net.on_binary(es::encode_frame(frame_at(32 * i)), clock.now_s(), reader.ring()).ok());
  const Pulled p = reader.pull();
  EXPECT_EQ(p.n_samples(), 128);
  EXPECT_TRUE(p.issues.empty());
  EXPECT_EQ(net.frames_accepted(), 4);
}

TEST(NetworkInput, FrameBeforeHello_NoHello) {
  NetworkInput net;
  ChunkRing ring(1024);
  EXPECT_EQ(net.on_binary(es::encode_frame(frame_at(0)), 0.0, ring).code, "stream.no_hello");
  EXPECT_EQ(ring.size_samples(), 0);
}

TEST(NetworkInput, WrongChannelCountGarbageAndRateChange_RejectedConnectionUsable) {
  NetworkInput net;
  ChunkRing ring(1024);
  ASSERT_TRUE(net.on_text(hello_json()).ok());
  EXPECT_EQ(net.on_binary(es::encode_frame(frame_at(0, 32, 3)), 0.0, ring).code, "stream.channel_count");
  const auto garbage = bytes_of({1, 2, 3, 4, 5});
  EXPECT_EQ(net.on_binary(garbage, 0.0, ring).code, "stream.truncated");
  auto half = es::encode_frame(frame_at(0));  // a peer that died mid-frame
  half.resize(half.size() / 2);
  EXPECT_EQ(net.on_binary(half, 0.0, ring).code, "stream.truncated");
  EXPECT_EQ(net.on_text(hello_json(256)).code, "stream.rate_change");
  EXPECT_EQ(net.info().srate_hz, 512.0);
  EXPECT_TRUE(net.on_text(hello_json()).ok());  // the same hello again is fine
  EXPECT_TRUE(net.on_binary(es::encode_frame(frame_at(0)), 0.0, ring).ok());  // still usable
  EXPECT_EQ(net.frames_rejected(), 4);
  EXPECT_EQ(ring.size_samples(), 32);
}

TEST(NetworkInput, Flood_MemoryBoundedAndOverflowReported) {
  SimulatedClock clock;
  NetworkInput net;
  SourceReader reader(net, clock, ReaderLimits{2048, 512, 1.0, 1.0});
  ASSERT_TRUE(net.on_text(hello_json()).ok());
  for (int i = 0; i < 1000; ++i) {
    ASSERT_TRUE(net.on_binary(es::encode_frame(frame_at(32 * i)), 0.0, reader.ring()).ok());
    EXPECT_LE(reader.ring().size_samples(), 2048);
  }
  const Pulled p = reader.pull();
  EXPECT_EQ(p.n_samples(), 2048);
  std::int64_t dropped = 0;
  for (const auto& s : p.issues)
    if (s.kind == StreamIssueKind::overflow) dropped += s.n_samples;
  EXPECT_EQ(dropped, 32000 - 2048);
  EXPECT_EQ(reader.ring().dropped_samples_total(), 32000 - 2048);
}

TEST(NetworkInput, PeerGone_ReaderDrainsThenReportsEnded) {
  SimulatedClock clock;
  NetworkInput net;
  SourceReader reader(net, clock);
  ASSERT_TRUE(net.on_text(hello_json()).ok());
  ASSERT_TRUE(net.on_binary(es::encode_frame(frame_at(0)), 0.0, reader.ring()).ok());
  net.close();
  EXPECT_EQ(reader.pull().n_samples(), 32);
  const Pulled p = reader.pull();
  ASSERT_EQ(p.issues.size(), 1u);
  EXPECT_EQ(p.issues[0].kind, StreamIssueKind::ended);
}
