// Readers of server/eeg on small files made at test time (no real data needed):
// the exo data set layout (csv + f32), EDF through libbiosig, and .mat tensors through libmatio.
#include <gtest/gtest.h>

#include "test_util.hpp"
#include <matio.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "reach/core/errors.hpp"
#include "reach/eeg/biosig_reader.hpp"
#include "reach/eeg/exo_dataset.hpp"
#include "reach/eeg/mat_reader.hpp"

namespace fs = std::filesystem;
using reach::DataError;
using reach::InvalidArgument;
using namespace reach::eeg;

namespace {

// A fresh directory under the system temp folder, removed with everything in it.
struct TempDir : reach::testing::TempDir {
  TempDir() : reach::testing::TempDir("reach_eeg_test") {}
};

void write_text(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream out(p, std::ios::binary);
  out << text;
}

void write_bytes(const fs::path& p, const std::vector<char>& bytes) {
  fs::create_directories(p.parent_path());
  std::ofstream out(p, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

using reach::testing::error_of;

// ------------------------------------------------------------------------------------------------
// The exo data set layout
// ------------------------------------------------------------------------------------------------
constexpr const char* kSessionsHeader =
    "session_id,subject,file,n_samples,n_channels,duration_s,n_trials,label_to_cue_s,"
    "trial_spacing_s,upstream_fif,upstream_fif_blob,upstream_events,note\n";
constexpr const char* kTrialsHeader =
    "session_id,subject,trial,cue_index,upstream_eve_sample,code,label,freq_hz,"
    "freq_led_measured_hz\n";

// Sample s of channel c in the tiny f32 files (exact in float32).
float tiny_value(int session, int c, std::int64_t s) {
  return static_cast<float>(1000 * session + 100 * c) + static_cast<float>(s) + 0.25f;
}

void write_f32(const fs::path& p, int session, std::int64_t n_samples, int n_channels = 8) {
  std::vector<char> bytes(static_cast<std::size_t>(n_samples * n_channels * 4));
  for (std::int64_t s = 0; s < n_samples; ++s)
    for (int c = 0; c < n_channels; ++c) {
      const float v = tiny_value(session, c, s);
      std::memcpy(bytes.data() + 4 * (n_channels * s + c), &v, 4);  // little-endian host
    }
  write_bytes(p, bytes);
}

// Two sessions of subject 01 and one of 02 (the last a duplicate, with a quoted note).
struct TinyDataset {
  std::string sessions = std::string(kSessionsHeader) +
      "sub-01_a,01,eeg/sub-01_a_eeg.f32,40,8,0.156,2,0.5,6.5,s01/a_raw.fif,abc123,s01/a-eve.fif,\n"
      "sub-01_b,01,eeg/sub-01_b_eeg.f32,30,8,0.117,1,0.5,6.5,s01/b_raw.fif,def456,s01/b-eve.fif,"
      "\"plain note, with a comma\"\n"
      "sub-02_a,02,eeg/sub-02_a_eeg.f32,40,8,0.156,2,3.0,9,s02/a_raw.fif,0123ff,s02/a-eve.fif,"
      "\"DUPLICATE: identical data and events to sub-01_a (a \"\"quoted\"\" word)\"\n";
  std::string trials = std::string(kTrialsHeader) +
      "sub-01_a,01,0,5,6,1,rest,,\n"
      "sub-01_a,01,1,20,21,2,13Hz,13,12.989\n"
      "sub-01_b,01,0,7,8,3,21Hz,21,21.051\n"
      "sub-02_a,02,0,5,6,1,rest,,\n"
      "sub-02_a,02,1,20,21,4,17Hz,17,17.017\n";

  void write(const fs::path& dir) const {
    write_text(dir / "sessions.csv", sessions);
    write_text(dir / "trials.csv", trials);
    write_f32(dir / "eeg" / "sub-01_a_eeg.f32", 0, 40);
    write_f32(dir / "eeg" / "sub-01_b_eeg.f32", 1, 30);
    write_f32(dir / "eeg" / "sub-02_a_eeg.f32", 0, 40);
  }
};

TEST(ExoDataset, Open_TinyLayout_ParsesSessionsTrialsAndDuplicateFlag) {
  TempDir tmp;
  TinyDataset{}.write(tmp.path());
  const ExoDataset ds = ExoDataset::open(tmp.path());

  ASSERT_EQ(ds.sessions().size(), 3u);
  const ExoSession& a = ds.sessions()[0];
  EXPECT_EQ(a.session_id, "sub-01_a");
  EXPECT_EQ(a.subject, "01");
  EXPECT_TRUE(a.file.is_absolute());
  EXPECT_EQ(fs::weakly_canonical(a.file), fs::weakly_canonical(tmp / "eeg/sub-01_a_eeg.f32"));
  EXPECT_EQ(a.n_samples, 40);
  EXPECT_EQ(a.n_channels, 8);
  EXPECT_DOUBLE_EQ(a.label_to_cue_s, 0.5);
  EXPECT_DOUBLE_EQ(a.trial_spacing_s, 6.5);
  EXPECT_EQ(a.note, "");
  EXPECT_FALSE(a.duplicate);

  ASSERT_EQ(a.trials.size(), 2u);
  EXPECT_EQ(a.trials[0].trial, 0);
  EXPECT_EQ(a.trials[0].cue_index, 5);
  EXPECT_EQ(a.trials[0].code, 1);
  EXPECT_EQ(a.trials[0].label, "rest");
  EXPECT_EQ(a.trials[0].freq_hz, 0.0);               // empty for rest
  EXPECT_EQ(a.trials[0].freq_led_measured_hz, 0.0);  // empty for rest
  EXPECT_EQ(a.trials[1].cue_index, 20);
  EXPECT_EQ(a.trials[1].code, 2);
  EXPECT_EQ(a.trials[1].label, "13Hz");
  EXPECT_DOUBLE_EQ(a.trials[1].freq_hz, 13.0);
  EXPECT_DOUBLE_EQ(a.trials[1].freq_led_measured_hz, 12.989);

  const ExoSession& b = ds.sessions()[1];
  EXPECT_EQ(b.note, "plain note, with a comma");
  EXPECT_FALSE(b.duplicate);
  ASSERT_EQ(b.trials.size(), 1u);
  EXPECT_EQ(b.trials[0].label, "21Hz");

  const ExoSession& c = ds.sessions()[2];
  EXPECT_TRUE(c.duplicate);
  EXPECT_EQ(c.note, "DUPLICATE: identical data and events to sub-01_a (a \"quoted\" word)");
  EXPECT_DOUBLE_EQ(c.label_to_cue_s, 3.0);
  EXPECT_DOUBLE_EQ(c.trial_spacing_s, 9.0);
  ASSERT_EQ(c.trials.size(), 2u);
  EXPECT_EQ(c.trials[1].code, 4);
  EXPECT_DOUBLE_EQ(c.trials[1].freq_led_measured_hz, 17.017);
}

TEST(ExoDataset, Subjects_AreSortedUniqueAndSessionsOfFilters) {
  TempDir tmp;
  TinyDataset{}.write(tmp.path());
  const ExoDataset ds = ExoDataset::open(tmp.path());
  EXPECT_EQ(ds.subjects(), (std::vector<std::string>{"01", "02"}));
  const auto s01 = ds.sessions_of("01");
  ASSERT_EQ(s01.size(), 2u);
  EXPECT_EQ(s01[0]->session_id, "sub-01_a");
  EXPECT_EQ(s01[1]->session_id, "sub-01_b");
  EXPECT_TRUE(ds.sessions_of("99").empty());
  EXPECT_EQ(ExoDataset::channel_names(),
            (std::vector<std::string>{"Oz", "O1", "O2", "PO3", "POz", "PO7", "PO8", "PO4"}));
}

TEST(ExoDataset, Load_TinySession_ReturnsChannelsBySamplesWithFileValuesAndCueEvents) {
  TempDir tmp;
  TinyDataset{}.write(tmp.path());
  const ExoDataset ds = ExoDataset::open(tmp.path());
  const Recording rec = ds.load(ds.sessions()[1]);
  EXPECT_EQ(rec.srate_hz, 256.0);
  EXPECT_EQ(rec.n_channels(), 8);
  EXPECT_EQ(rec.n_samples(), 30);
  EXPECT_EQ(rec.channel_names, ExoDataset::channel_names());
  EXPECT_EQ(rec.source, ds.sessions()[1].file);
  for (int c = 0; c < 8; ++c)
    for (int s = 0; s < 30; ++s) ASSERT_EQ(rec.data(c, s), tiny_value(1, c, s)) << c << "," << s;
  ASSERT_EQ(rec.events.size(), 1u);
  EXPECT_EQ(rec.events[0].sample, 7);
  EXPECT_EQ(rec.events[0].code, 3);
  EXPECT_EQ(rec.events[0].label, "21Hz");

  const Recording a = ds.load(ds.sessions()[0]);
  ASSERT_EQ(a.events.size(), 2u);
  EXPECT_EQ(a.events[0].sample, 5);
  EXPECT_EQ(a.events[1].sample, 20);
  EXPECT_EQ(a.events[1].code, 2);
}

TEST(ExoDataset, Load_TruncatedF32_ThrowsNamingFileExpectedAndFoundBytes) {
  TempDir tmp;
  TinyDataset{}.write(tmp.path());
  const ExoDataset ds = ExoDataset::open(tmp.path());
  fs::resize_file(tmp / "eeg/sub-01_a_eeg.f32", 40 * 8 * 4 - 6);
  const std::string msg = error_of<DataError>([&] { ds.load(ds.sessions()[0]); }, "data.truncated");
  EXPECT_NE(msg.find("sub-01_a_eeg.f32"), std::string::npos) << msg;
  EXPECT_NE(msg.find("1280"), std::string::npos) << msg;  // expected bytes
  EXPECT_NE(msg.find("1274"), std::string::npos) << msg;  // found bytes
}

TEST(ExoDataset, Load_LongerF32_ThrowsBadShape) {
  TempDir tmp;
  TinyDataset{}.write(tmp.path());
  const ExoDataset ds = ExoDataset::open(tmp.path());
  write_f32(tmp / "eeg/sub-01_a_eeg.f32", 0, 41);
  const std::string msg = error_of<DataError>([&] { ds.load(ds.sessions()[0]); }, "data.bad_shape");
  EXPECT_NE(msg.find("1312"), std::string::npos) << msg;
}

TEST(ExoDataset, Load_MissingF32_ThrowsNotFoundNamingFile) {
  TempDir tmp;
  TinyDataset{}.write(tmp.path());
  const ExoDataset ds = ExoDataset::open(tmp.path());
  fs::remove(tmp / "eeg/sub-01_b_eeg.f32");
  const std::string msg = error_of<DataError>([&] { ds.load(ds.sessions()[1]); }, "data.not_found");
  EXPECT_NE(msg.find("sub-01_b_eeg.f32"), std::string::npos) << msg;
}

TEST(ExoDataset, Load_NanSample_ThrowsNonFiniteNamingChannelAndSample) {
  TempDir tmp;
  TinyDataset{}.write(tmp.path());
  const ExoDataset ds = ExoDataset::open(tmp.path());
  {
    std::fstream f(tmp / "eeg/sub-01_a_eeg.f32", std::ios::in | std::ios::out | std::ios::binary);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    f.seekp(4 * (8 * 11 + 3));  // sample 11, channel 3 (PO3)
    f.write(reinterpret_cast<const char*>(&nan), 4);
  }
  const std::string msg = error_of<DataError>([&] { ds.load(ds.sessions()[0]); }, "data.non_finite");
  EXPECT_NE(msg.find("PO3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("sample 11"), std::string::npos) << msg;
}

TEST(ExoDataset, Open_MissingTrialsCsv_ThrowsNamingFile) {
  TempDir tmp;
  TinyDataset{}.write(tmp.path());
  fs::remove(tmp / "trials.csv");
  const std::string msg = error_of<DataError>([&] { ExoDataset::open(tmp.path()); }, "data.not_found");
  EXPECT_NE(msg.find("trials.csv"), std::string::npos) << msg;
}

TEST(ExoDataset, Open_MissingSessionsCsv_ThrowsNamingFile) {
  TempDir tmp;
  TinyDataset{}.write(tmp.path());
  fs::remove(tmp / "sessions.csv");
  const std::string msg = error_of<DataError>([&] { ExoDataset::open(tmp.path()); }, "data.not_found");
  EXPECT_NE(msg.find("sessions.csv"), std::string::npos) << msg;
}

TEST(ExoDataset, Open_MissingDirectory_ThrowsNotFound) {
  TempDir tmp;
  const std::string msg =
      error_of<DataError>([&] { ExoDataset::open(tmp / "nope"); }, "data.not_found");
  EXPECT_NE(msg.find("nope"), std::string::npos) << msg;
}

TEST(ExoDataset, Open_RowWithWrongColumnCount_ThrowsNamingLineAndCounts) {
  TempDir tmp;
  TinyDataset t;
  t.trials = std::string(kTrialsHeader) + "sub-01_a,01,0,5,6,1,rest,,\nsub-01_a,01,1,20,21,2,13Hz,13\n";
  t.write(tmp.path());
  const std::string msg = error_of<DataError>([&] { ExoDataset::open(tmp.path()); }, "data.parse");
  EXPECT_NE(msg.find("trials.csv line 3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("expected 9 fields"), std::string::npos) << msg;
  EXPECT_NE(msg.find("found 8"), std::string::npos) << msg;
}

TEST(ExoDataset, Open_NonNumericField_ThrowsNamingColumnAndValue) {
  TempDir tmp;
  TinyDataset t;
  t.sessions = std::string(kSessionsHeader) +
      "sub-01_a,01,eeg/sub-01_a_eeg.f32,4O,8,0.156,2,0.5,6.5,x,y,z,\n";
  t.write(tmp.path());
  const std::string msg = error_of<DataError>([&] { ExoDataset::open(tmp.path()); }, "data.parse");
  EXPECT_NE(msg.find("sessions.csv line 2"), std::string::npos) << msg;
  EXPECT_NE(msg.find("n_samples"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'4O'"), std::string::npos) << msg;
}

TEST(ExoDataset, Open_NonNumericFrequency_ThrowsNamingColumn) {
  TempDir tmp;
  TinyDataset t;
  t.trials = std::string(kTrialsHeader) + "sub-01_a,01,0,5,6,1,rest,,\n"
             "sub-01_a,01,1,20,21,2,13Hz,13 Hz,12.989\nsub-01_b,01,0,7,8,3,21Hz,21,21.051\n"
             "sub-02_a,02,0,5,6,1,rest,,\nsub-02_a,02,1,20,21,4,17Hz,17,17.017\n";
  t.write(tmp.path());
  const std::string msg = error_of<DataError>([&] { ExoDataset::open(tmp.path()); }, "data.parse");
  EXPECT_NE(msg.find("freq_hz"), std::string::npos) << msg;
  EXPECT_NE(msg.find("line 3"), std::string::npos) << msg;
}

TEST(ExoDataset, Open_MissingColumn_ThrowsNamingColumn) {
  TempDir tmp;
  TinyDataset t;
  t.trials = "session_id,subject,trial,upstream_eve_sample,code,label,freq_hz,freq_led_measured_hz\n";
  t.write(tmp.path());
  const std::string msg = error_of<DataError>([&] { ExoDataset::open(tmp.path()); }, "data.parse");
  EXPECT_NE(msg.find("trials.csv"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'cue_index'"), std::string::npos) << msg;
}

TEST(ExoDataset, Open_UnterminatedQuote_ThrowsNamingLine) {
  TempDir tmp;
  TinyDataset t;
  t.sessions = std::string(kSessionsHeader) +
      "sub-01_a,01,eeg/sub-01_a_eeg.f32,40,8,0.156,2,0.5,6.5,x,y,z,\"open note\n";
  t.write(tmp.path());
  const std::string msg = error_of<DataError>([&] { ExoDataset::open(tmp.path()); }, "data.parse");
  EXPECT_NE(msg.find("line 2"), std::string::npos) << msg;
  EXPECT_NE(msg.find("closing quote"), std::string::npos) << msg;
}

TEST(ExoDataset, Open_EmptySessionsCsv_ThrowsParse) {
  TempDir tmp;
  TinyDataset t;
  t.sessions = "";
  t.write(tmp.path());
  const std::string msg = error_of<DataError>([&] { ExoDataset::open(tmp.path()); }, "data.parse");
  EXPECT_NE(msg.find("sessions.csv"), std::string::npos) << msg;
}

TEST(ExoDataset, Open_TrialOfUnknownSession_ThrowsNamingSession) {
  TempDir tmp;
  TinyDataset t;
  t.trials += "sub-05_x,05,0,5,6,1,rest,,\n";
  t.write(tmp.path());
  const std::string msg =
      error_of<DataError>([&] { ExoDataset::open(tmp.path()); }, "data.inconsistent");
  EXPECT_NE(msg.find("sub-05_x"), std::string::npos) << msg;
  EXPECT_NE(msg.find("trials.csv line 7"), std::string::npos) << msg;
}

TEST(ExoDataset, Open_TrialCountDiffersFromSessions_ThrowsNamingBothCounts) {
  TempDir tmp;
  TinyDataset t;
  t.trials += "sub-01_b,01,1,9,10,2,13Hz,13,12.989\n";
  t.write(tmp.path());
  const std::string msg =
      error_of<DataError>([&] { ExoDataset::open(tmp.path()); }, "data.inconsistent");
  EXPECT_NE(msg.find("expected 1 trials for session sub-01_b"), std::string::npos) << msg;
  EXPECT_NE(msg.find("found 2"), std::string::npos) << msg;
}

TEST(ExoDataset, Open_CueIndexPastTheEnd_ThrowsNamingRange) {
  TempDir tmp;
  TinyDataset t;
  t.trials = std::string(kTrialsHeader) + "sub-01_a,01,0,5,6,1,rest,,\n"
             "sub-01_a,01,1,40,41,2,13Hz,13,12.989\nsub-01_b,01,0,7,8,3,21Hz,21,21.051\n"
             "sub-02_a,02,0,5,6,1,rest,,\nsub-02_a,02,1,20,21,4,17Hz,17,17.017\n";
  t.write(tmp.path());
  const std::string msg = error_of<DataError>([&] { ExoDataset::open(tmp.path()); }, "data.parse");
  EXPECT_NE(msg.find("[0, 40)"), std::string::npos) << msg;
}

TEST(ExoDataset, Open_CrlfLineEndsAndBom_AreAccepted) {
  TempDir tmp;
  TinyDataset t;
  auto crlf = [](std::string s) {
    std::string out;
    for (char ch : s) {
      if (ch == '\n') out += '\r';
      out += ch;
    }
    return out;
  };
  t.sessions = "\xEF\xBB\xBF" + crlf(t.sessions);
  t.trials = crlf(t.trials) + "\r\n";  // and a trailing blank line
  t.write(tmp.path());
  const ExoDataset ds = ExoDataset::open(tmp.path());
  ASSERT_EQ(ds.sessions().size(), 3u);
  EXPECT_EQ(ds.sessions()[0].session_id, "sub-01_a");
  EXPECT_TRUE(ds.sessions()[2].duplicate);
  EXPECT_EQ(ds.sessions()[1].note, "plain note, with a comma");
  EXPECT_DOUBLE_EQ(ds.sessions()[2].trials[1].freq_led_measured_hz, 17.017);
}

TEST(ExoDataset, Open_WrongChannelCount_ThrowsBadShape) {
  TempDir tmp;
  TinyDataset t;
  t.sessions = std::string(kSessionsHeader) +
      "sub-01_a,01,eeg/sub-01_a_eeg.f32,40,4,0.156,2,0.5,6.5,x,y,z,\n";
  t.write(tmp.path());
  const std::string msg = error_of<DataError>([&] { ExoDataset::open(tmp.path()); }, "data.bad_shape");
  EXPECT_NE(msg.find("expected 8 channels"), std::string::npos) << msg;
}

// ------------------------------------------------------------------------------------------------
// EDF through libbiosig (files written by hand: a plain EDF header and int16 records)
// ------------------------------------------------------------------------------------------------
struct EdfChannel {
  std::string label;
  double phys_min, phys_max;
  int dig_min, dig_max;
  int samples_per_record;
  std::function<std::vector<char>(int record)> record_bytes;  // exactly 2*samples_per_record
};

std::string field(const std::string& s, std::size_t width) {
  std::string out = s.substr(0, width);
  out.resize(width, ' ');
  return out;
}
std::string num_field(double v, std::size_t width) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g", v);
  return field(buf, width);
}

void write_edf(const fs::path& p, const std::vector<EdfChannel>& chans, int n_records,
               double record_s, bool edf_plus) {
  const std::size_t ns = chans.size();
  std::string h;
  h += field("0", 8);
  h += field("X X X X", 80);
  h += field("Startdate 01-JAN-2020 X X X", 80);
  h += "01.01.20";
  h += "12.00.00";
  h += num_field(static_cast<double>(256 * (ns + 1)), 8);
  h += field(edf_plus ? "EDF+C" : "", 44);
  h += num_field(n_records, 8);
  h += num_field(record_s, 8);
  h += num_field(static_cast<double>(ns), 4);
  for (const auto& c : chans) h += field(c.label, 16);
  for (const auto& c : chans) h += field(c.label == "EDF Annotations" ? "" : "AgAgCl", 80);
  for (const auto& c : chans) h += field(c.label == "EDF Annotations" ? "" : "uV", 8);
  for (const auto& c : chans) h += num_field(c.phys_min, 8);
  for (const auto& c : chans) h += num_field(c.phys_max, 8);
  for (const auto& c : chans) h += num_field(c.dig_min, 8);
  for (const auto& c : chans) h += num_field(c.dig_max, 8);
  for (std::size_t k = 0; k < ns; ++k) h += field("", 80);
  for (const auto& c : chans) h += num_field(c.samples_per_record, 8);
  for (std::size_t k = 0; k < ns; ++k) h += field("", 32);
  std::vector<char> bytes(h.begin(), h.end());
  for (int r = 0; r < n_records; ++r)
    for (const auto& c : chans) {
      const auto rec = c.record_bytes(r);
      EXPECT_EQ(rec.size(), static_cast<std::size_t>(2 * c.samples_per_record));
      bytes.insert(bytes.end(), rec.begin(), rec.end());
    }
  write_bytes(p, bytes);
}

std::vector<char> int16_record(int n, const std::function<int(int)>& value) {
  std::vector<char> out(static_cast<std::size_t>(2 * n));
  for (int i = 0; i < n; ++i) {
    const auto v = static_cast<std::uint16_t>(static_cast<std::int16_t>(value(i)));
    out[static_cast<std::size_t>(2 * i)] = static_cast<char>(v & 0xFF);
    out[static_cast<std::size_t>(2 * i + 1)] = static_cast<char>(v >> 8);
  }
  return out;
}

// Two EEG channels at 128 Hz, 3 one-second records; digital value 10*s + c, scale 0.1 µV/bit.
std::vector<EdfChannel> edf_eeg_channels(int dig_limit = 32767) {
  std::vector<EdfChannel> ch;
  for (int c = 0; c < 2; ++c) {
    const double cal = 0.1;
    ch.push_back({c == 0 ? "Cz" : "Oz", -cal * (dig_limit + 1), cal * dig_limit, -(dig_limit + 1),
                  dig_limit, 128, [c](int r) {
                    return int16_record(128, [c, r](int i) { return 10 * (128 * r + i) + c; });
                  }});
  }
  return ch;
}

TEST(ReadBiosig, Edf_ReturnsLabelsRateAndCalibratedSamples) {
  TempDir tmp;
  write_edf(tmp / "a.edf", edf_eeg_channels(), 3, 1.0, false);
  const Recording rec = read_biosig(tmp / "a.edf");
  EXPECT_EQ(rec.source, tmp / "a.edf");
  EXPECT_DOUBLE_EQ(rec.srate_hz, 128.0);
  EXPECT_EQ(rec.channel_names, (std::vector<std::string>{"Cz", "Oz"}));
  ASSERT_EQ(rec.n_channels(), 2);
  ASSERT_EQ(rec.n_samples(), 384);
  for (int c = 0; c < 2; ++c)
    for (int s = 0; s < 384; ++s)
      ASSERT_NEAR(rec.data(c, s), 0.1 * (10 * s + c), 1e-9) << c << "," << s;
  EXPECT_TRUE(rec.events.empty());
}

TEST(ReadBiosig, EdfPlusAnnotations_BecomeEventsWithSampleDurationAndLabel) {
  TempDir tmp;
  auto ch = edf_eeg_channels();
  // EDF+ annotation channel: each record starts with its time-keeping TAL.
  ch.push_back({"EDF Annotations", -1, 1, -32768, 32767, 30, [](int r) {
                  std::string tal = "+" + std::to_string(r) + "\x14\x14";
                  tal.push_back('\0');
                  if (r == 1) {
                    tal += "+1.5\x15";
                    tal += "0.25\x14stim_a\x14";
                    tal.push_back('\0');
                  }
                  std::vector<char> out(tal.begin(), tal.end());
                  out.resize(60, '\0');
                  return out;
                }});
  write_edf(tmp / "plus.edf", ch, 3, 1.0, true);
  const Recording rec = read_biosig(tmp / "plus.edf");
  EXPECT_EQ(rec.channel_names, (std::vector<std::string>{"Cz", "Oz"}));
  ASSERT_EQ(rec.n_samples(), 384);
  EXPECT_NEAR(rec.data(1, 200), 0.1 * 2001, 1e-9);
  ASSERT_EQ(rec.events.size(), 1u);
  EXPECT_EQ(rec.events[0].sample, 192);  // 1.5 s at 128 Hz, 0-based
  EXPECT_EQ(rec.events[0].duration_samples, 32);
  EXPECT_EQ(rec.events[0].label, "stim_a");
}

TEST(ReadBiosig, OverflowDetection_TurnsOutOfRangeSamplesIntoNanOnlyWhenAsked) {
  TempDir tmp;
  auto ch = edf_eeg_channels(1000);  // digital range [-1001, 1000], samples go up to 3831
  write_edf(tmp / "ovf.edf", ch, 3, 1.0, false);

  // Default: no overflow detection, the stored values scaled.
  const Recording plain = read_biosig(tmp / "ovf.edf");
  EXPECT_NEAR(plain.data(0, 300), 0.1 * 3000, 1e-9);

  BiosigOptions detect;
  detect.overflow_detection = true;
  const std::string msg =
      error_of<DataError>([&] { read_biosig(tmp / "ovf.edf", detect); }, "data.non_finite");
  EXPECT_NE(msg.find("ovf.edf"), std::string::npos) << msg;

  detect.allow_non_finite = true;
  const Recording marked = read_biosig(tmp / "ovf.edf", detect);
  EXPECT_NEAR(marked.data(0, 50), 0.1 * 500, 1e-9);  // within range: unchanged
  EXPECT_TRUE(std::isnan(marked.data(0, 300)));       // beyond DigMax: NaN
}

TEST(ReadBiosig, MissingFile_ThrowsNotFound) {
  TempDir tmp;
  const std::string msg =
      error_of<DataError>([&] { read_biosig(tmp / "none.gdf"); }, "data.not_found");
  EXPECT_NE(msg.find("none.gdf"), std::string::npos) << msg;
}

TEST(ReadBiosig, EmptyFile_ThrowsTruncated) {
  TempDir tmp;
  write_text(tmp / "empty.gdf", "");
  error_of<DataError>([&] { read_biosig(tmp / "empty.gdf"); }, "data.truncated");
}

// Found by fuzz_biosig: files that look almost like GDF made libbiosig's sopen fread a NULL
// FILE* (a segfault, i.e. a crafted upload could kill the server). They never reach it now.
TEST(ReadBiosig, FuzzFoundNearGdfMagic_IsRefusedBeforeLibbiosig) {
  TempDir tmp;
  for (const std::string& head : {std::string("GDFALPHA-TRACE-MEDICAL 1.25X"), std::string("GD    P4O")}) {
    write_text(tmp / "crafted.gdf", head + std::string(2048 - head.size(), '\0'));
    const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "crafted.gdf"); }, "data.parse");
    EXPECT_NE(msg.find("not a GDF, EDF or BDF file"), std::string::npos) << msg;
  }
}

TEST(ReadBiosig, NotABiosignalFile_ThrowsParseNamingFile) {
  TempDir tmp;
  std::string junk = "session_id,subject\n";
  for (int k = 0; k < 200; ++k) junk += "this is not a recording\n";
  write_text(tmp / "junk.csv", junk);
  const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "junk.csv"); }, "data.parse");
  EXPECT_NE(msg.find("junk.csv"), std::string::npos) << msg;
}

TEST(ReadBiosig, TruncatedEdf_ThrowsTruncatedNamingSizes) {
  TempDir tmp;
  write_edf(tmp / "cut.edf", edf_eeg_channels(), 3, 1.0, false);
  const auto full = fs::file_size(tmp / "cut.edf");
  fs::resize_file(tmp / "cut.edf", full - 100);
  const std::string msg = error_of<DataError>([&] { read_biosig(tmp / "cut.edf"); }, "data.truncated");
  EXPECT_NE(msg.find("cut.edf"), std::string::npos) << msg;
}

TEST(ReadBiosig, OpenVibeNames_CoverTheExoCodes) {
  EXPECT_EQ(openvibe_stimulation_name(openvibe::kExperimentStart), "ExperimentStart");
  EXPECT_EQ(openvibe_stimulation_name(openvibe::kExperimentStop), "ExperimentStop");
  EXPECT_EQ(openvibe_stimulation_name(openvibe::kVisualStimulationStart), "VisualStimulationStart");
  EXPECT_EQ(openvibe_stimulation_name(openvibe::kVisualStimulationStop), "VisualStimulationStop");
  EXPECT_EQ(openvibe_stimulation_name(33024), "Label_00");
  EXPECT_EQ(openvibe_stimulation_name(33027), "Label_03");
  EXPECT_EQ(openvibe_stimulation_name(33024 + 0x1F), "Label_1F");
  EXPECT_EQ(openvibe_stimulation_name(12), "");
}

// ------------------------------------------------------------------------------------------------
// .mat tensors through libmatio (files written with libmatio itself)
// ------------------------------------------------------------------------------------------------
constexpr std::array<const char*, 4> kRole = {"targets", "channels", "samples", "blocks"};

// The value stored at (target t, channel c, sample s, block b).
double tensor_value(std::size_t t, std::size_t c, std::size_t s, std::size_t b) {
  return 1000.0 * static_cast<double>(t) + 100.0 * static_cast<double>(c) +
         static_cast<double>(s) + 0.1 * static_cast<double>(b);
}

struct Tensor {
  std::array<int, 4> role_of;        // role at each stored position
  std::array<std::size_t, 4> dims;   // stored dims
  std::vector<double> values;        // column-major

  std::string axes() const {
    std::string s;
    for (int k = 0; k < 4; ++k) {
      if (k > 0) s += ',';
      s += kRole[static_cast<std::size_t>(role_of[k])];
    }
    return s;
  }
};

// sizes by role: targets, channels, samples, blocks.
Tensor make_tensor(std::array<int, 4> role_of, std::array<std::size_t, 4> size_by_role) {
  Tensor T{role_of, {}, {}};
  for (int k = 0; k < 4; ++k) T.dims[static_cast<std::size_t>(k)] = size_by_role[static_cast<std::size_t>(role_of[k])];
  T.values.resize(T.dims[0] * T.dims[1] * T.dims[2] * T.dims[3]);
  std::array<std::size_t, 4> i{};
  for (i[3] = 0; i[3] < T.dims[3]; ++i[3])
    for (i[2] = 0; i[2] < T.dims[2]; ++i[2])
      for (i[1] = 0; i[1] < T.dims[1]; ++i[1])
        for (i[0] = 0; i[0] < T.dims[0]; ++i[0]) {
          std::array<std::size_t, 4> by_role{};
          for (int k = 0; k < 4; ++k) by_role[static_cast<std::size_t>(role_of[k])] = i[static_cast<std::size_t>(k)];
          const std::size_t lin = i[0] + T.dims[0] * (i[1] + T.dims[1] * (i[2] + T.dims[2] * i[3]));
          T.values[lin] = tensor_value(by_role[0], by_role[1], by_role[2], by_role[3]);
        }
  return T;
}

// Writes one variable; data must hold the elements of class cls (column-major).
void write_mat_var(const fs::path& p, const std::string& name, matio_classes cls, matio_types type,
                   std::vector<std::size_t> dims, void* data, mat_ft version = MAT_FT_MAT5,
                   matio_compression comp = MAT_COMPRESSION_NONE, int opt = 0,
                   const std::string& extra_var = "") {
  mat_t* mat = Mat_CreateVer(p.c_str(), nullptr, version);
  ASSERT_NE(mat, nullptr) << p;
  if (!extra_var.empty()) {
    double one = 1.0;
    std::size_t d[2] = {1, 1};
    matvar_t* v = Mat_VarCreate(extra_var.c_str(), MAT_C_DOUBLE, MAT_T_DOUBLE, 2, d, &one, 0);
    ASSERT_NE(v, nullptr);
    EXPECT_EQ(Mat_VarWrite(mat, v, comp), 0);
    Mat_VarFree(v);
  }
  matvar_t* v = Mat_VarCreate(name.c_str(), cls, type, static_cast<int>(dims.size()), dims.data(),
                              data, opt);
  ASSERT_NE(v, nullptr);
  EXPECT_EQ(Mat_VarWrite(mat, v, comp), 0);
  Mat_VarFree(v);
  Mat_Close(mat);
}

void write_tensor(const fs::path& p, const Tensor& T, const std::string& name = "data",
                  matio_classes cls = MAT_C_DOUBLE, mat_ft version = MAT_FT_MAT5,
                  matio_compression comp = MAT_COMPRESSION_NONE) {
  std::vector<std::size_t> dims(T.dims.begin(), T.dims.end());
  if (cls == MAT_C_DOUBLE) {
    std::vector<double> v = T.values;
    write_mat_var(p, name, MAT_C_DOUBLE, MAT_T_DOUBLE, dims, v.data(), version, comp, 0, "fs");
  } else if (cls == MAT_C_SINGLE) {
    std::vector<float> v(T.values.begin(), T.values.end());
    write_mat_var(p, name, MAT_C_SINGLE, MAT_T_SINGLE, dims, v.data(), version, comp, 0, "fs");
  } else {
    std::vector<std::int32_t> v;
    for (double x : T.values) v.push_back(static_cast<std::int32_t>(std::lround(x * 10)));
    write_mat_var(p, name, MAT_C_INT32, MAT_T_INT32, dims, v.data(), version, comp, 0, "fs");
  }
}

MatTensorOptions options_for(const Tensor& T, std::size_t n_targets) {
  MatTensorOptions o;
  o.axes = T.axes();
  o.srate_hz = 250.0;
  for (std::size_t t = 0; t < n_targets; ++t) o.frequencies_hz.push_back(8.0 + static_cast<double>(t));
  return o;
}

// Checks every epoch against tensor_value (conv maps the exact value to what the class stores).
void expect_epochs(const Epochs& e, std::size_t n_t, std::size_t n_c, std::size_t n_b,
                   std::size_t onset, std::size_t keep,
                   const std::function<double(double)>& conv = [](double x) { return x; }) {
  ASSERT_EQ(e.trials.size(), n_t * n_b);
  ASSERT_EQ(e.labels.size(), n_t * n_b);
  ASSERT_EQ(e.blocks.size(), n_t * n_b);
  for (std::size_t b = 0; b < n_b; ++b)
    for (std::size_t t = 0; t < n_t; ++t) {
      const std::size_t k = b * n_t + t;  // ordered by block, then target
      EXPECT_EQ(e.labels[k], static_cast<int>(t));
      EXPECT_EQ(e.blocks[k], static_cast<int>(b));
      ASSERT_EQ(e.trials[k].rows(), static_cast<Eigen::Index>(n_c));
      ASSERT_EQ(e.trials[k].cols(), static_cast<Eigen::Index>(keep));
      for (std::size_t c = 0; c < n_c; ++c)
        for (std::size_t s = 0; s < keep; ++s)
          ASSERT_EQ(e.trials[k](static_cast<Eigen::Index>(c), static_cast<Eigen::Index>(s)),
                    conv(tensor_value(t, c, onset + s, b)))
              << "t=" << t << " c=" << c << " s=" << s << " b=" << b;
    }
}

TEST(ReadMatTensor, EveryAxisOrder_ReturnsTheValueOfEachTargetChannelSampleBlock) {
  std::array<int, 4> perm = {0, 1, 2, 3};
  int tested = 0;
  do {
    TempDir tmp;
    const Tensor T = make_tensor(perm, {3, 4, 20, 2});
    write_tensor(tmp / "t.mat", T);
    const Epochs e = read_mat_tensor(tmp / "t.mat", options_for(T, 3));
    SCOPED_TRACE(T.axes());
    expect_epochs(e, 3, 4, 2, 0, 20);
    ++tested;
  } while (std::next_permutation(perm.begin(), perm.end()));
  EXPECT_EQ(tested, 24);
}

TEST(ReadMatTensor, TsinghuaAndNakanishiOrders_MetadataAndKnownIndices) {
  TempDir tmp;
  // Tsinghua benchmark: channels x samples x targets x blocks.
  const Tensor tsinghua = make_tensor({1, 2, 0, 3}, {5, 3, 30, 2});
  write_tensor(tmp / "S1.mat", tsinghua);
  MatTensorOptions o = options_for(tsinghua, 5);
  EXPECT_EQ(o.axes, "channels,samples,targets,blocks");
  o.channel_names = {"Pz", "O1", "Oz"};
  const Epochs e = read_mat_tensor(tmp / "S1.mat", o);
  EXPECT_EQ(e.srate_hz, 250.0);
  EXPECT_EQ(e.frequencies_hz, o.frequencies_hz);
  EXPECT_EQ(e.channel_names, o.channel_names);
  ASSERT_EQ(e.trials.size(), 10u);
  EXPECT_EQ(e.trials[7](2, 13), 1000 * 2 + 100 * 2 + 13 + 0.1);  // block 1, target 2
  EXPECT_EQ(e.labels[7], 2);
  EXPECT_EQ(e.blocks[7], 1);

  // Nakanishi 12-class: targets x channels x samples x blocks.
  const Tensor nak = make_tensor({0, 1, 2, 3}, {4, 3, 25, 3});
  write_tensor(tmp / "s1.mat", nak, "eeg");
  MatTensorOptions n = options_for(nak, 4);
  n.variable = "eeg";
  EXPECT_EQ(n.axes, "targets,channels,samples,blocks");
  const Epochs en = read_mat_tensor(tmp / "s1.mat", n);
  EXPECT_EQ(en.channel_names, (std::vector<std::string>{"ch1", "ch2", "ch3"}));
  ASSERT_EQ(en.trials.size(), 12u);
  EXPECT_EQ(en.trials[2 * 4 + 3](1, 24), 1000 * 3 + 100 * 1 + 24 + 0.1 * 2);
}

TEST(ReadMatTensor, SingleClass_IsConvertedToDouble) {
  TempDir tmp;
  const Tensor T = make_tensor({1, 2, 0, 3}, {3, 4, 20, 2});
  write_tensor(tmp / "single.mat", T, "data", MAT_C_SINGLE);
  const Epochs e = read_mat_tensor(tmp / "single.mat", options_for(T, 3));
  expect_epochs(e, 3, 4, 2, 0, 20, [](double x) { return static_cast<double>(static_cast<float>(x)); });
}

TEST(ReadMatTensor, Int32Class_IsConvertedToDouble) {
  TempDir tmp;
  const Tensor T = make_tensor({0, 1, 2, 3}, {3, 4, 20, 2});
  write_tensor(tmp / "int.mat", T, "data", MAT_C_INT32);
  const Epochs e = read_mat_tensor(tmp / "int.mat", options_for(T, 3));
  expect_epochs(e, 3, 4, 2, 0, 20, [](double x) { return static_cast<double>(std::lround(x * 10)); });
}

TEST(ReadMatTensor, CompressedV5AndV73Files_ReadTheSame) {
  TempDir tmp;
  const Tensor T = make_tensor({1, 2, 0, 3}, {3, 4, 20, 2});
  write_tensor(tmp / "z.mat", T, "data", MAT_C_DOUBLE, MAT_FT_MAT5, MAT_COMPRESSION_ZLIB);
  expect_epochs(read_mat_tensor(tmp / "z.mat", options_for(T, 3)), 3, 4, 2, 0, 20);
  write_tensor(tmp / "h5.mat", T, "data", MAT_C_SINGLE, MAT_FT_MAT73);
  expect_epochs(read_mat_tensor(tmp / "h5.mat", options_for(T, 3)), 3, 4, 2, 0, 20,
                [](double x) { return static_cast<double>(static_cast<float>(x)); });
}

TEST(ReadMatTensor, OnsetAndNSamples_SelectTheWindow) {
  TempDir tmp;
  const Tensor T = make_tensor({1, 2, 0, 3}, {3, 4, 20, 2});
  write_tensor(tmp / "t.mat", T);
  MatTensorOptions o = options_for(T, 3);
  o.onset_sample = 5;
  o.n_samples = 10;
  expect_epochs(read_mat_tensor(tmp / "t.mat", o), 3, 4, 2, 5, 10);
  o.n_samples = -1;  // all that remain
  expect_epochs(read_mat_tensor(tmp / "t.mat", o), 3, 4, 2, 5, 15);
  o.onset_sample = 19;
  o.n_samples = 1;  // the last sample only
  expect_epochs(read_mat_tensor(tmp / "t.mat", o), 3, 4, 2, 19, 1);
}

TEST(ReadMatTensor, Rank3Variable_IsOneBlock) {
  TempDir tmp;
  const Tensor T = make_tensor({1, 2, 0, 3}, {3, 4, 20, 1});
  std::vector<double> v = T.values;
  write_mat_var(tmp / "r3.mat", "data", MAT_C_DOUBLE, MAT_T_DOUBLE, {4, 20, 3}, v.data());
  expect_epochs(read_mat_tensor(tmp / "r3.mat", options_for(T, 3)), 3, 4, 1, 0, 20);
}

TEST(ReadMatTensor, OnsetOrNSamplesOutOfRange_ThrowsInvalidArgumentNamingTheRange) {
  TempDir tmp;
  const Tensor T = make_tensor({1, 2, 0, 3}, {3, 4, 20, 2});
  write_tensor(tmp / "t.mat", T);
  MatTensorOptions o = options_for(T, 3);
  o.onset_sample = 20;
  std::string msg = error_of<InvalidArgument>([&] { read_mat_tensor(tmp / "t.mat", o); },
                                              "core.invalid_argument");
  EXPECT_NE(msg.find("onset_sample"), std::string::npos) << msg;
  EXPECT_NE(msg.find("[0, 20)"), std::string::npos) << msg;

  o.onset_sample = 5;
  o.n_samples = 16;
  msg = error_of<InvalidArgument>([&] { read_mat_tensor(tmp / "t.mat", o); }, "core.invalid_argument");
  EXPECT_NE(msg.find("n_samples"), std::string::npos) << msg;
  EXPECT_NE(msg.find("[1, 15]"), std::string::npos) << msg;

  o.n_samples = 0;
  error_of<InvalidArgument>([&] { read_mat_tensor(tmp / "t.mat", o); }, "core.invalid_argument");
  o.n_samples = -1;
  o.onset_sample = -1;
  error_of<InvalidArgument>([&] { read_mat_tensor(tmp / "t.mat", o); }, "core.invalid_argument");
}

TEST(ReadMatTensor, FrequencyCountDiffersFromTargets_ThrowsNamingBothCounts) {
  TempDir tmp;
  const Tensor T = make_tensor({1, 2, 0, 3}, {3, 4, 20, 2});
  write_tensor(tmp / "t.mat", T);
  MatTensorOptions o = options_for(T, 2);
  const std::string msg = error_of<InvalidArgument>([&] { read_mat_tensor(tmp / "t.mat", o); },
                                                    "core.invalid_argument");
  EXPECT_NE(msg.find("2 frequencies"), std::string::npos) << msg;
  EXPECT_NE(msg.find("3 targets"), std::string::npos) << msg;
  o.frequencies_hz.clear();
  error_of<InvalidArgument>([&] { read_mat_tensor(tmp / "t.mat", o); }, "core.invalid_argument");
}

TEST(ReadMatTensor, ChannelNameCountDiffers_ThrowsInvalidArgument) {
  TempDir tmp;
  const Tensor T = make_tensor({1, 2, 0, 3}, {3, 4, 20, 2});
  write_tensor(tmp / "t.mat", T);
  MatTensorOptions o = options_for(T, 3);
  o.channel_names = {"a", "b"};
  const std::string msg = error_of<InvalidArgument>([&] { read_mat_tensor(tmp / "t.mat", o); },
                                                    "core.invalid_argument");
  EXPECT_NE(msg.find("4 channels"), std::string::npos) << msg;
}

TEST(ReadMatTensor, BadAxesOption_ThrowsInvalidArgument) {
  TempDir tmp;
  const Tensor T = make_tensor({1, 2, 0, 3}, {3, 4, 20, 2});
  write_tensor(tmp / "t.mat", T);
  for (const char* axes : {"channels,samples,targets", "channels,samples,targets,blocks,extra",
                           "channels,samples,targets,targets", "chan,samples,targets,blocks", "",
                           "channels;samples;targets;blocks"}) {
    MatTensorOptions o = options_for(T, 3);
    o.axes = axes;
    const std::string msg = error_of<InvalidArgument>([&] { read_mat_tensor(tmp / "t.mat", o); },
                                                      "core.invalid_argument");
    EXPECT_NE(msg.find("axes"), std::string::npos) << msg;
  }
  MatTensorOptions spaced = options_for(T, 3);
  spaced.axes = " Channels, samples ,targets,BLOCKS";  // spaces and case are tolerated
  expect_epochs(read_mat_tensor(tmp / "t.mat", spaced), 3, 4, 2, 0, 20);
}

TEST(ReadMatTensor, BadRateOption_ThrowsInvalidArgument) {
  TempDir tmp;
  const Tensor T = make_tensor({1, 2, 0, 3}, {3, 4, 20, 2});
  write_tensor(tmp / "t.mat", T);
  MatTensorOptions o = options_for(T, 3);
  o.srate_hz = 0.0;
  error_of<InvalidArgument>([&] { read_mat_tensor(tmp / "t.mat", o); }, "core.invalid_argument");
}

TEST(ReadMatTensor, MissingFile_ThrowsNotFoundNamingFile) {
  TempDir tmp;
  const Tensor T = make_tensor({1, 2, 0, 3}, {3, 4, 20, 2});
  const std::string msg = error_of<DataError>(
      [&] { read_mat_tensor(tmp / "absent.mat", options_for(T, 3)); }, "data.not_found");
  EXPECT_NE(msg.find("absent.mat"), std::string::npos) << msg;
}

TEST(ReadMatTensor, NotAMatFile_ThrowsParse) {
  TempDir tmp;
  write_text(tmp / "fake.mat", std::string(300, 'x'));
  const Tensor T = make_tensor({1, 2, 0, 3}, {3, 4, 20, 2});
  const std::string msg = error_of<DataError>(
      [&] { read_mat_tensor(tmp / "fake.mat", options_for(T, 3)); }, "data.parse");
  EXPECT_NE(msg.find("fake.mat"), std::string::npos) << msg;
}

TEST(ReadMatTensor, MissingVariable_ThrowsNamingItAndListingTheOthers) {
  TempDir tmp;
  const Tensor T = make_tensor({1, 2, 0, 3}, {3, 4, 20, 2});
  write_tensor(tmp / "t.mat", T, "eeg");
  const std::string msg = error_of<DataError>(
      [&] { read_mat_tensor(tmp / "t.mat", options_for(T, 3)); }, "data.missing_variable");
  EXPECT_NE(msg.find("'data'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("eeg"), std::string::npos) << msg;
  EXPECT_NE(msg.find("fs"), std::string::npos) << msg;
}

TEST(ReadMatTensor, WrongRank_ThrowsBadShapeNamingTheShape) {
  TempDir tmp;
  const Tensor T = make_tensor({1, 2, 0, 3}, {3, 4, 20, 2});
  std::vector<double> v(4 * 20, 1.0);
  write_mat_var(tmp / "r2.mat", "data", MAT_C_DOUBLE, MAT_T_DOUBLE, {4, 20}, v.data());
  std::string msg = error_of<DataError>([&] { read_mat_tensor(tmp / "r2.mat", options_for(T, 3)); },
                                        "data.bad_shape");
  EXPECT_NE(msg.find("rank 2"), std::string::npos) << msg;

  std::vector<double> v5(4 * 20 * 3 * 2 * 2, 1.0);
  write_mat_var(tmp / "r5.mat", "data", MAT_C_DOUBLE, MAT_T_DOUBLE, {4, 20, 3, 2, 2}, v5.data());
  msg = error_of<DataError>([&] { read_mat_tensor(tmp / "r5.mat", options_for(T, 3)); },
                            "data.bad_shape");
  EXPECT_NE(msg.find("rank 5"), std::string::npos) << msg;
  EXPECT_NE(msg.find("[4 x 20 x 3 x 2 x 2]"), std::string::npos) << msg;
}

TEST(ReadMatTensor, ComplexData_ThrowsBadType) {
  TempDir tmp;
  const Tensor T = make_tensor({1, 2, 0, 3}, {3, 4, 20, 2});
  std::vector<double> re = T.values, im(T.values.size(), 0.5);
  mat_complex_split_t z{re.data(), im.data()};
  write_mat_var(tmp / "c.mat", "data", MAT_C_DOUBLE, MAT_T_DOUBLE, {4, 20, 3, 2}, &z, MAT_FT_MAT5,
                MAT_COMPRESSION_NONE, MAT_F_COMPLEX);
  const std::string msg = error_of<DataError>(
      [&] { read_mat_tensor(tmp / "c.mat", options_for(T, 3)); }, "data.bad_type");
  EXPECT_NE(msg.find("complex"), std::string::npos) << msg;
}

TEST(ReadMatTensor, CharVariable_ThrowsBadType) {
  TempDir tmp;
  const Tensor T = make_tensor({1, 2, 0, 3}, {3, 4, 20, 2});
  char text[] = "hello";
  write_mat_var(tmp / "s.mat", "data", MAT_C_CHAR, MAT_T_UINT8, {1, 5}, text);
  const std::string msg = error_of<DataError>(
      [&] { read_mat_tensor(tmp / "s.mat", options_for(T, 3)); }, "data.bad_type");
  EXPECT_NE(msg.find("char"), std::string::npos) << msg;
}

}  // namespace
