// GDF 2.20, EDF+ and BDF+ written by biosig_writer and read back through the reader the service
// uses (read_biosig, libbiosig): rate, names, samples (GDF exact, EDF/BDF within half a digital
// step) and events survive; the header bytes are what the specifications say; what a format
// cannot hold is refused by name; the file appears whole or not at all.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <unistd.h>

#include "reach/core/errors.hpp"
#include "reach/eeg/biosig_reader.hpp"
#include "reach/eeg/biosig_writer.hpp"
#include "test_util.hpp"

namespace {

using namespace reach;
using namespace reach::eeg;
namespace fs = std::filesystem;

constexpr EegFileFormat kFormats[] = {EegFileFormat::gdf, EegFileFormat::edf, EegFileFormat::bdf};

// n samples of 3 channels at 512 Hz, float32 values as every source of the system delivers,
// events with and without labels, one at the last sample and one past it.
Recording sample_recording(std::int64_t n = 5 * 512 + 37, double srate = 512.0) {
  Recording r;
  r.srate_hz = srate;
  r.channel_names = {"Pz", "POz", "Oz"};
  r.data = (reach::testing::gaussian(3, static_cast<int>(n), 5) * 7.5).cast<float>().cast<double>();
  r.events = {{0, 0x2003, 1024, "cue:3"}, {1024, 0x2103, 300, ""}, {1024, 0x2104, 0, "flicker:4"},
              {2000, 33024, 0, "Label_00"}, {n - 1, 65535, 0, ""}, {n, 7, 0, "end"}};
  return r;
}

std::vector<unsigned char> bytes_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::string text_at(const std::vector<unsigned char>& b, std::size_t at, std::size_t n) {
  std::string s(b.begin() + static_cast<std::ptrdiff_t>(at), b.begin() + static_cast<std::ptrdiff_t>(at + n));
  while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
  return s;
}

std::uint64_t le_at(const std::vector<unsigned char>& b, std::size_t at, std::size_t n) {
  std::uint64_t v = 0;
  for (std::size_t k = n; k-- > 0;) v = (v << 8) | b[at + k];
  return v;
}

// The physical and digital ranges of signal k of an EDF/BDF header, parsed from its text.
struct EdfScale {
  double pmin, pmax, dmin, dmax;
  double step() const { return (pmax - pmin) / (dmax - dmin); }
};
EdfScale edf_scale(const std::vector<unsigned char>& b, std::size_t k) {
  const std::size_t ns = std::stoul(text_at(b, 252, 4));
  const std::size_t o = 256 + (16 + 80 + 8) * ns;
  return {std::stod(text_at(b, o + 8 * k, 8)), std::stod(text_at(b, o + 8 * ns + 8 * k, 8)),
          std::stod(text_at(b, o + 16 * ns + 8 * k, 8)), std::stod(text_at(b, o + 24 * ns + 8 * k, 8))};
}

std::string expected_text(const Event& e) { return e.label.empty() ? std::to_string(e.code) : e.label; }

void expect_round_trip(const Recording& r, EegFileFormat f, const fs::path& p) {
  SCOPED_TRACE(std::string(to_string(f)) + " at " + std::to_string(r.srate_hz) + " Hz, " +
               std::to_string(r.n_samples()) + " samples");
  write_eeg_file(r, p, f, {"S07", "calibration 3", "uV"});
  const EegRecordLayout layout = eeg_record_layout(r, f);
  Recording back;
  try {
    back = read_biosig(p);
  } catch (const std::exception& e) {
    ADD_FAILURE() << "read_biosig: " << e.what();
    return;
  }
  EXPECT_EQ(back.srate_hz, r.srate_hz);
  EXPECT_EQ(back.channel_names, r.channel_names);
  ASSERT_EQ(back.data.rows(), r.data.rows());
  ASSERT_EQ(back.n_samples(), r.n_samples() + layout.padded_samples);
  const Eigen::MatrixXd err = (back.data.leftCols(r.n_samples()) - r.data).cwiseAbs();
  if (f == EegFileFormat::gdf) {
    EXPECT_EQ(err.maxCoeff(), 0.0);
  } else {
    const auto b = bytes_of(p);
    for (Eigen::Index k = 0; k < r.data.rows(); ++k) {
      const EdfScale s = edf_scale(b, static_cast<std::size_t>(k));
      const double bound = r.data.row(k).cwiseAbs().maxCoeff();
      EXPECT_GE(s.pmax, bound) << k;                      // the range holds the data ...
      EXPECT_LE(s.pmax, bound * (1 + 1e-5) + 1e-5) << k;  // ... and is no wider than 7 characters need
      EXPECT_EQ(s.pmin, -s.pmax) << k;
      EXPECT_LE(err.row(k).maxCoeff(), s.step() / 2 * (1 + 1e-9)) << k;
    }
  }
  if (layout.padded_samples > 0) {
    EXPECT_EQ(back.data.rightCols(layout.padded_samples).cwiseAbs().maxCoeff(), 0.0);
  }
  ASSERT_EQ(back.events.size(), r.events.size());
  Recording sorted = r;
  sort_events(sorted);
  for (std::size_t i = 0; i < r.events.size(); ++i) {
    const Event &want = sorted.events[i], &got = back.events[i];
    EXPECT_EQ(got.sample, want.sample) << i;
    EXPECT_EQ(got.duration_samples, want.duration_samples) << i;
    if (f == EegFileFormat::gdf)
      EXPECT_EQ(got.code, want.code) << i;  // GDF keeps the code; its label is the reader's name for it
    else
      EXPECT_EQ(got.label, expected_text(want)) << i;  // EDF+/BDF+ keep the text of the TAL
  }
  EXPECT_FALSE(fs::exists(p.string() + ".part"));
}

TEST(EegFileWriter, EachFormat_ReadBackByLibbiosig_GivesRateNamesSamplesAndEvents) {
  const reach::testing::TempDir dir("reach_eegfile");
  for (const auto f : kFormats) expect_round_trip(sample_recording(), f, dir / (std::string("rec.") + to_string(f)));
}

TEST(EegFileWriter, ALengthThatDividesIntoShortRecords_IsNotPadded) {
  // 158 280 samples at 512 Hz (a 309.14 s calibration): records of 120 samples = 0.234375 s.
  const reach::testing::TempDir dir("reach_eegfile_exact");
  const Recording r = sample_recording(158280);
  for (const auto f : kFormats) {
    const EegRecordLayout l = eeg_record_layout(r, f);
    EXPECT_EQ(l.samples_per_record, 120) << to_string(f);
    EXPECT_EQ(l.padded_samples, 0) << to_string(f);
    EXPECT_EQ(l.record_duration, f == EegFileFormat::gdf ? "15/64" : "0.234375") << to_string(f);
    expect_round_trip(r, f, dir / (std::string("rec.") + to_string(f)));
  }
}

TEST(EegFileWriter, OtherRates_ThirdsOfASecondAndHalfHertz_KeepTheEventSamples) {
  const reach::testing::TempDir dir("reach_eegfile_rates");
  // 300 Hz: 1/300 s is no finite decimal (TAL onsets rounded up at 10 decimals); 3001 is prime.
  // 500.5 Hz: records of 2 s (1001 samples) hold whole samples.
  for (const auto& [rate, n] : {std::pair<double, std::int64_t>{300.0, 3001}, {500.5, 3003}, {250.0, 77285}}) {
    const Recording r = sample_recording(n, rate);
    for (const auto f : kFormats) expect_round_trip(r, f, dir / (std::string("rec.") + to_string(f)));
  }
  EXPECT_EQ(eeg_record_layout(sample_recording(3003, 500.5), EegFileFormat::edf).record_duration, "2");
  // 77285 = 5 x 13 x 29 x 41 at 250 Hz: 205 samples (0.82 s) would read back as 250.00000000000003.
  EXPECT_EQ(eeg_record_layout(sample_recording(77285, 250.0), EegFileFormat::edf).record_duration, "0.26");
  EXPECT_EQ(eeg_record_layout(sample_recording(77285, 250.0), EegFileFormat::gdf).record_duration, "13/50");
  EXPECT_EQ(eeg_record_layout(sample_recording(3001, 300.0), EegFileFormat::gdf).samples_per_record, 1);
  const EegRecordLayout padded = eeg_record_layout(sample_recording(3001, 300.0), EegFileFormat::edf);
  EXPECT_EQ(padded.samples_per_record, 300);
  EXPECT_EQ(padded.padded_samples, 299);
  EXPECT_EQ(padded.record_duration, "1");
}

TEST(EegFileWriter, GdfHeader_Is220WithoutHeader3_DurationAsTwoUint32_MicrovoltCode_EventTableMode3) {
  const reach::testing::TempDir dir("reach_eegfile_gdf");
  const Recording r = sample_recording();
  write_eeg_file(r, dir / "rec.gdf", EegFileFormat::gdf, {"S07", "calibration 3", "uV"});
  const auto b = bytes_of(dir / "rec.gdf");
  const std::size_t ns = 3;
  EXPECT_EQ(text_at(b, 0, 8), "GDF 2.20");
  EXPECT_EQ(text_at(b, 8, 66), "S07");
  EXPECT_EQ(text_at(b, 88, 64), "calibration 3");
  EXPECT_EQ(le_at(b, 168, 8), 0u);  // no start date
  EXPECT_EQ(le_at(b, 176, 8), 0u);  // no birth date
  EXPECT_EQ(le_at(b, 184, 2), ns + 1);  // header blocks: no header 3
  const EegRecordLayout l = eeg_record_layout(r, EegFileFormat::gdf);
  EXPECT_EQ(le_at(b, 236, 8), static_cast<std::uint64_t>(l.n_records));
  EXPECT_EQ(le_at(b, 244, 4), 371u);  // 371 samples / 512 Hz, 7 records x 371 = 2597
  EXPECT_EQ(le_at(b, 248, 4), 512u);
  EXPECT_EQ(le_at(b, 252, 2), ns);
  const std::size_t o_dimcode = 256 + (16 + 80 + 6) * ns;
  for (std::size_t k = 0; k < ns; ++k) EXPECT_EQ(le_at(b, o_dimcode + 2 * k, 2), 4275u) << k;
  const std::size_t o_type = 256 + (16 + 80 + 6 + 2 + 32 + 68 + 12 + 4) * ns;
  for (std::size_t k = 0; k < ns; ++k) EXPECT_EQ(le_at(b, o_type + 4 * k, 4), 16u) << k;  // float32
  const std::size_t et = 256 * (ns + 1) + 4 * ns * static_cast<std::size_t>(r.n_samples());
  ASSERT_EQ(b.size(), et + 8 + 12 * r.events.size());
  EXPECT_EQ(b[et], 3);
  EXPECT_EQ(le_at(b, et + 1, 3), r.events.size());
  float fs = 0;
  std::memcpy(&fs, &b[et + 4], 4);
  EXPECT_EQ(fs, 512.0f);
  EXPECT_EQ(le_at(b, et + 8, 4), 1u);  // POS of sample 0: the file is 1-based
  EXPECT_EQ(le_at(b, et + 8 + 4 * 6, 2), 0x2003u);
  EXPECT_EQ(le_at(b, et + 8 + 8 * 6, 4), 1024u);  // DUR
}

TEST(EegFileWriter, EdfHeader_HoldsTheSubjectCodeOnlyAndAnnotationsLast) {
  const reach::testing::TempDir dir("reach_eegfile_edf");
  for (const bool bdf : {false, true}) {
    const fs::path p = dir / (bdf ? "rec.bdf" : "rec.edf");
    write_eeg_file(sample_recording(), p, bdf ? EegFileFormat::bdf : EegFileFormat::edf, {"S 07", "calibration 3", "uV"});
    const auto b = bytes_of(p);
    if (bdf) {
      EXPECT_EQ(b[0], 0xFF);
      EXPECT_EQ(text_at(b, 1, 7), "BIOSEMI");
    } else {
      EXPECT_EQ(text_at(b, 0, 8), "0");
    }
    EXPECT_EQ(text_at(b, 8, 80), "S_07 X X X");  // code, sex, birth date, name
    EXPECT_EQ(text_at(b, 88, 80), "Startdate X calibration_3 X X");
    EXPECT_EQ(text_at(b, 168, 16), "01.01.8500.00.00");  // EDF+'s unknown start
    EXPECT_EQ(text_at(b, 184, 8), std::to_string(256 * 5));
    EXPECT_EQ(text_at(b, 192, 44), bdf ? "BDF+C" : "EDF+C");
    EXPECT_EQ(text_at(b, 244, 8), "1");
    EXPECT_EQ(text_at(b, 252, 4), "4");
    EXPECT_EQ(text_at(b, 256 + 16 * 3, 16), bdf ? "BDF Annotations" : "EDF Annotations");
    EXPECT_EQ(text_at(b, 256 + 96 * 4, 8), "uV");
    // No user name of the machine that wrote it in the header.
    const std::string all(b.begin(), b.end()), header = all.substr(0, 256 * 5);
    for (const char* var : {"USER", "LOGNAME"}) {
      const char* u = std::getenv(var);
      if (u != nullptr && std::strlen(u) >= 2) {
        EXPECT_EQ(header.find(u), std::string::npos) << var << " " << u;
      }
    }
    // The first record's annotations start with the time-keeping TAL, then the first event.
    const std::size_t bytes = bdf ? 3 : 2, spr = 512;
    const std::size_t ann = 256 * 5 + bytes * 3 * spr;
    const std::string nul(1, '\0');
    const std::string want = "+0\x14\x14" + nul + "+0\x15" + "2\x14" + "cue:3\x14" + nul;  // 2 s = 1024 samples
    EXPECT_EQ(all.substr(ann, want.size()), want);
  }
}

TEST(EegFileWriter, WritesThroughAPartFile_ReplacingAnOldFileWhole) {
  const reach::testing::TempDir dir("reach_eegfile_part");
  const fs::path p = dir / "rec.edf";
  { std::ofstream(p) << "old"; }
  write_eeg_file(sample_recording(), p, EegFileFormat::edf);
  EXPECT_GT(fs::file_size(p), 1000u);
  EXPECT_FALSE(fs::exists(dir / "rec.edf.part"));
  Recording bad = sample_recording();
  bad.data(1, 7) = 2e7;  // beyond EDF's 8-character range: refused before anything is written
  EXPECT_THROW(write_eeg_file(bad, dir / "new.edf", EegFileFormat::edf), InvalidArgument);
  EXPECT_FALSE(fs::exists(dir / "new.edf"));
  EXPECT_FALSE(fs::exists(dir / "new.edf.part"));
}

TEST(EegFileWriter, WhatAFormatCannotHold_IsRefusedByName) {
  const reach::testing::TempDir dir("reach_eegfile_bad");
  const auto param_of = [&](const Recording& r, EegFileFormat f, const EegFileOptions& o = {}) {
    try {
      write_eeg_file(r, dir / "x.out", f, o);
    } catch (const InvalidArgument& e) {
      EXPECT_FALSE(fs::exists(dir / "x.out.part"));
      return e.param();
    }
    return std::string("(nothing thrown)");
  };
  Recording r = sample_recording();
  r.events.push_back({10, 70000, 0, ""});
  EXPECT_EQ(param_of(r, EegFileFormat::gdf), "recording event");
  EXPECT_EQ(param_of(r, EegFileFormat::edf), "(nothing thrown)");  // EDF+ writes the code as text
  r = sample_recording();
  r.events.push_back({-1, 1, 0, ""});
  EXPECT_EQ(param_of(r, EegFileFormat::bdf), "recording event");
  r = sample_recording();
  r.events.push_back({10, 1, 0, "two\x14parts"});
  EXPECT_EQ(param_of(r, EegFileFormat::edf), "recording event label");
  r.events.back().label = "bad \xff utf-8";
  EXPECT_EQ(param_of(r, EegFileFormat::bdf), "recording event label");
  r = sample_recording();
  r.channel_names.pop_back();
  EXPECT_EQ(param_of(r, EegFileFormat::gdf), "recording channel_names");
  r = sample_recording();
  r.channel_names[1] = "a name of 17 char";
  EXPECT_EQ(param_of(r, EegFileFormat::edf), "recording channel_names");
  r.channel_names[1] = "EDF Annotations";
  EXPECT_EQ(param_of(r, EegFileFormat::edf), "recording channel_names");
  r = sample_recording();
  r.data(2, 100) = NAN;
  EXPECT_EQ(param_of(r, EegFileFormat::gdf), "recording data");
  r = sample_recording();
  r.data(0, 5) = -1e7;
  EXPECT_EQ(param_of(r, EegFileFormat::bdf), "recording data");
  r.data(0, 5) = 1e39;
  EXPECT_EQ(param_of(r, EegFileFormat::gdf), "recording data");
  r = sample_recording();
  r.srate_hz = 0;
  EXPECT_EQ(param_of(r, EegFileFormat::edf), "recording srate_hz");
  r.srate_hz = 1.0 / 3.0;
  EXPECT_EQ(param_of(r, EegFileFormat::gdf), "recording srate_hz");
  r = sample_recording();
  r.data.resize(3, 0);
  EXPECT_EQ(param_of(r, EegFileFormat::gdf), "recording samples");
  EXPECT_EQ(param_of(sample_recording(), EegFileFormat::edf, {"", "", "furlong"}), "EegFileOptions::physical_unit");
  EXPECT_EQ(param_of(sample_recording(), EegFileFormat::gdf, {"Zoë", "", "uV"}), "EegFileOptions::subject_code");
  EXPECT_EQ(param_of(sample_recording(), EegFileFormat::gdf, {"", std::string(65, 'r'), "uV"}),
            "EegFileOptions::recording_id");
  try {
    (void)eeg_file_format_from("xdf");
    ADD_FAILURE() << "xdf accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.param(), "format");
  }
  EXPECT_EQ(eeg_file_format_from("bdf"), EegFileFormat::bdf);
}

TEST(EegFileWriter, AnUnwritablePath_IsWriteFailedNamingTheFile) {
  const reach::testing::TempDir dir("reach_eegfile_io");
  for (const auto f : kFormats) {
    const std::string why = reach::testing::error_of<DataError>(
        [&] { write_eeg_file(sample_recording(), dir / "no" / "such" / "d.out", f); }, "data.write_failed");
    EXPECT_NE(why.find("d.out"), std::string::npos) << why;
  }
}

// The service's call, kept compiling and behaving.
TEST(GdfWriter, WriteGdf_IsTheGdfOfWriteEegFile) {
  const reach::testing::TempDir dir("reach_gdf");
  const Recording r = sample_recording();
  write_gdf(r, dir / "a.gdf", {"S07", "calibration 3", "uV"});
  write_eeg_file(r, dir / "b.gdf", EegFileFormat::gdf, {"S07", "calibration 3", "uV"});
  EXPECT_EQ(bytes_of(dir / "a.gdf"), bytes_of(dir / "b.gdf"));
  try {
    write_gdf(r, dir / "c.gdf", {"", "", "furlong"});
    ADD_FAILURE() << "furlong accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.param(), "GdfWriteOptions::physical_unit");
  }
  const std::string why =
      reach::testing::error_of<DataError>([&] { write_gdf(r, dir / "no" / "such" / "d.gdf"); }, "data.write_failed");
  EXPECT_NE(why.find("d.gdf"), std::string::npos) << why;
}

}  // namespace

namespace {

TEST(BiosigHeader, ReadsRateChannelsLengthAndEventCount_WithoutTheSamples) {
  const reach::testing::TempDir dir("reach_biosig_header");
  reach::eeg::Recording r;
  r.srate_hz = 512.0;
  r.channel_names = {"Pz", "Oz"};
  r.data = Eigen::MatrixXd::Zero(2, 5120);
  r.events = {{512, 0x2103, 3584, "flicker:3"}, {4096, 0x2200, 100, "rest"}};
  reach::eeg::write_eeg_file(r, dir / "h.gdf", reach::eeg::EegFileFormat::gdf);
  const auto h = reach::eeg::read_biosig_header(dir / "h.gdf");
  EXPECT_EQ(h.srate_hz, 512.0);
  EXPECT_EQ(h.channel_names, r.channel_names);
  EXPECT_EQ(h.n_samples, 5120);
  EXPECT_EQ(h.n_events, 2);
  EXPECT_EQ(h.format, "GDF");
  // A file that is not one is refused as read_biosig refuses it.
  std::ofstream(dir / "bad.gdf", std::ios::binary) << std::string(4096, '\0');
  EXPECT_THROW(reach::eeg::read_biosig_header(dir / "bad.gdf"), reach::DataError);
}

}  // namespace
