// The offline evaluation pipeline on a small synthetic data set written in the real layout
// (sessions.csv, trials.csv, eeg/*.f32), so it runs without the shared data.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "reach/core/errors.hpp"
#include "reach/eval/offline_eval.hpp"

namespace {

namespace fs = std::filesystem;
using namespace reach::eval;

constexpr int kChannels = 8;
constexpr double kFs = 256.0;

// Two subjects × two sessions; 4 trials per class (13, 17, 21 Hz) + 2 rest per session.
// Stimulation is phase-locked to the cue when `phase_locked`, else a random phase per trial.
class SyntheticDataset : public ::testing::Test {
protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("reach-eval-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
                                        "-" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "eeg");
  }
  void TearDown() override { fs::remove_all(dir_); }

  void write(bool phase_locked, double snr = 0.5) {
    std::ofstream sessions(dir_ / "sessions.csv"), trials(dir_ / "trials.csv");
    sessions << "session_id,subject,file,n_samples,n_channels,duration_s,n_trials,label_to_cue_s,trial_spacing_s,"
                "upstream_fif,upstream_fif_blob,upstream_events,note\n";
    trials << "session_id,subject,trial,cue_index,upstream_eve_sample,code,label,freq_hz,freq_led_measured_hz\n";
    std::mt19937 rng(7);
    std::normal_distribution<double> noise(0.0, 1.0);
    std::uniform_real_distribution<double> phase(0.0, 2 * std::numbers::pi);
    const std::array<std::pair<const char*, double>, 4> classes{{{"rest", 0}, {"13Hz", 13}, {"21Hz", 21}, {"17Hz", 17}}};
    for (int subject = 1; subject <= 2; ++subject)
      for (int session = 0; session < 2; ++session) {
        const std::string id = "sub-0" + std::to_string(subject) + "_s" + std::to_string(session);
        const int n_trials = 14;
        const long spacing = static_cast<long>(6.5 * kFs), n = spacing * (n_trials + 1);
        std::vector<float> data(static_cast<std::size_t>(n * kChannels));
        for (auto& v : data) v = static_cast<float>(noise(rng));
        for (int t = 0; t < n_trials; ++t) {
          const int code = t < 2 ? 1 : 2 + (t - 2) % 3;  // 2 rest, then 13/21/17 Hz in turn
          const auto& [label, f] = classes[static_cast<std::size_t>(code - 1)];
          const long cue = spacing / 2 + t * spacing;
          trials << id << ",0" << subject << "," << t << "," << cue << "," << cue + 1 << "," << code << "," << label << ",";
          if (f > 0) trials << f << "," << f + 0.01 << "\n";
          else trials << ",\n";
          if (f == 0) continue;
          const double ph = phase_locked ? 0.3 : phase(rng);
          for (long s = 0; s < static_cast<long>(5 * kFs); ++s)
            for (int c = 0; c < kChannels; ++c) {
              const double tt = static_cast<double>(s) / kFs;
              const double v = snr * (1.0 + 0.1 * c) *
                               (std::sin(2 * std::numbers::pi * f * tt + ph) + 0.5 * std::sin(4 * std::numbers::pi * f * tt + ph));
              data[static_cast<std::size_t>((cue + s) * kChannels + c)] += static_cast<float>(v);
            }
        }
        sessions << id << ",0" << subject << ",eeg/" << id << "_eeg.f32," << n << "," << kChannels << "," << n / kFs << ","
                 << n_trials << ",0.5,6.5,x,x,x,\n";
        std::ofstream f32(dir_ / "eeg" / (id + "_eeg.f32"), std::ios::binary);
        f32.write(reinterpret_cast<const char*>(data.data()), static_cast<std::streamsize>(data.size() * sizeof(float)));
      }
  }

  EvalOptions options() const {
    EvalOptions o = plain_protocol(dir_);
    o.offset_s = 0.5;
    o.window_s = 1.0;
    return o;
  }

  fs::path dir_;
};

TEST_F(SyntheticDataset, Cca_ScoresEveryTrialOfEverySubject) {
  write(false);
  const EvalResult r = evaluate(options());
  ASSERT_EQ(r.subjects.size(), 2u);
  for (const auto& s : r.subjects) {
    EXPECT_EQ(s.n, 24);  // 2 sessions × 12 stimulus trials; rest is not a class here
    EXPECT_EQ(s.correct, 24) << "S" << s.subject;
    EXPECT_DOUBLE_EQ(s.accuracy, 1.0);
    EXPECT_NEAR(s.itr_bits_per_min, std::log2(3.0) * 60.0, 1e-9);  // T = 1 s window
    int total = 0;
    for (const auto& row : s.confusion)
      for (int v : row) total += v;
    EXPECT_EQ(total, s.n);
  }
  EXPECT_DOUBLE_EQ(r.mean_accuracy, 1.0);
  EXPECT_EQ(r.frequencies_hz, (std::vector<double>{13, 17, 21}));
}

TEST_F(SyntheticDataset, MeasuredFrequencies_AreTakenFromTrialsCsv) {
  write(false);
  EvalOptions o = options();
  o.frequencies = FrequencySet::measured;
  const EvalResult r = evaluate(o);
  ASSERT_EQ(r.frequencies_hz.size(), 3u);
  EXPECT_NEAR(r.frequencies_hz[0], 13.01, 1e-9);
  EXPECT_NEAR(r.frequencies_hz[2], 21.01, 1e-9);
}

TEST_F(SyntheticDataset, Etrca_LeaveOneSessionOut_WorksOnPhaseLockedData) {
  write(true, 0.3);
  EvalOptions o = options();
  o.method = Method::etrca;
  o.window_s = 0.5;
  const EvalResult r = evaluate(o);
  for (const auto& s : r.subjects) EXPECT_GE(s.accuracy, 0.9) << "S" << s.subject;
}

TEST_F(SyntheticDataset, WindowsOutsideTheRecording_AreCountedAsSkipped) {
  write(false);
  EvalOptions o = options();
  o.offset_s = 9.0;  // the last trial's window ends past the recording
  const EvalResult r = evaluate(o);
  EXPECT_GT(r.skipped_trials, 0);
}

TEST_F(SyntheticDataset, JsonOutput_HasTheDocumentedFields) {
  write(false);
  const std::string j = to_json(evaluate(options()));
  for (const char* key : {"\"method\":\"cca\"", "\"window_s\":1.0", "\"subjects\":", "\"subject\":\"01\"", "\"n\":24",
                          "\"correct\":24", "\"accuracy\":1.0", "\"itr_bits_per_min\":", "\"mean_accuracy\":1.0"})
    EXPECT_NE(j.find(key), std::string::npos) << key << " missing in " << j;
}

TEST_F(SyntheticDataset, BadRequests_NameWhatIsWrong) {
  write(false);
  EvalOptions o = options();
  o.subjects = {"42"};
  try {
    evaluate(o);
    FAIL() << "unknown subject accepted";
  } catch (const reach::InvalidArgument& e) {
    EXPECT_EQ(e.param(), "--subjects");
    EXPECT_NE(std::string(e.what()).find("42"), std::string::npos);
  }
  o = options();
  o.classes = {"13Hz", "99Hz"};
  EXPECT_THROW(evaluate(o), reach::InvalidArgument);
  o = options();
  o.classes = {"13Hz", "rest"};
  EXPECT_THROW(evaluate(o), reach::InvalidArgument);
  o = options();
  o.window_s = 0.0;
  EXPECT_THROW(evaluate(o), reach::InvalidArgument);
  o = options();
  o.dataset = dir_ / "nowhere";
  EXPECT_THROW(evaluate(o), reach::DataError);
}

TEST(EvalOptionParsing, FilterSpecs_ParseTheCommandLineForms) {
  const auto band = parse_band("--bandpass", "6-90:4");
  ASSERT_TRUE(band);
  EXPECT_DOUBLE_EQ(band->low_hz, 6);
  EXPECT_DOUBLE_EQ(band->high_hz, 90);
  EXPECT_EQ(band->order, 4);
  EXPECT_EQ(parse_band("--bandpass", "5-60")->order, 4);
  EXPECT_FALSE(parse_band("--bandpass", "off"));
  const auto hp = parse_cutoff("--highpass", "12:10");
  EXPECT_DOUBLE_EQ(hp->hz, 12);
  EXPECT_EQ(hp->order, 10);
  const auto notch = parse_notch("--notch", "50:30");
  EXPECT_DOUBLE_EQ(notch->q, 30);
  EXPECT_DOUBLE_EQ(parse_notch("--notch", "60")->q, 35);
  for (const char* bad : {"90-6", "6-", "a-b", "6-90:x", "6-90:0", ""})
    EXPECT_THROW(parse_band("--bandpass", bad), reach::InvalidArgument) << bad;
  EXPECT_THROW(parse_cutoff("--highpass", "-3"), reach::InvalidArgument);
  EXPECT_THROW(parse_notch("--notch", "50:0"), reach::InvalidArgument);
  EXPECT_EQ(parse_method("etrca"), Method::etrca);
  EXPECT_THROW(parse_method("lda"), reach::InvalidArgument);
  EXPECT_EQ(parse_filtering("causal"), Filtering::causal);
  EXPECT_EQ(parse_offset_from("label"), OffsetFrom::label);
  EXPECT_EQ(parse_filter_scope("epoch"), FilterScope::epoch);
}

TEST(EvalProtocols, Lin2007_IsTheAuthorsCcaScript) {
  const EvalOptions o = lin2007_protocol("x");
  EXPECT_EQ(o.window_s, 4.0);
  EXPECT_EQ(o.offset_s, 2.0);
  EXPECT_EQ(o.offset_from, OffsetFrom::label);
  EXPECT_EQ(o.n_harmonics, 7);
  EXPECT_EQ(o.frequencies, FrequencySet::measured);
  EXPECT_EQ(o.filter_scope, FilterScope::epoch);
  ASSERT_TRUE(o.highpass);
  EXPECT_EQ(o.highpass->order, 10);
  EXPECT_FALSE(o.bandpass);
}

}  // namespace

// A Tsinghua-benchmark-shaped .mat file: data(channels, samples, targets, blocks) at 250 Hz,
// stimulation from sample 125, phase-locked (the same phase at onset in every block).
#include <matio.h>

namespace {

class MatDataset : public ::testing::Test {
protected:
  static constexpr int kCh = 6, kSamples = 125 + 250, kTargets = 4, kBlocks = 4;
  static constexpr double kMatFs = 250.0;
  const std::vector<double> freqs{8.0, 10.0, 12.0, 15.0};

  void SetUp() override {
    path_ = fs::temp_directory_path() /
            ("reach-eval-mat-" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + ".mat");
    std::vector<double> v(static_cast<std::size_t>(kCh) * kSamples * kTargets * kBlocks);
    std::mt19937 rng(11);
    std::normal_distribution<double> noise(0.0, 1.0);
    for (int b = 0; b < kBlocks; ++b)
      for (int t = 0; t < kTargets; ++t)
        for (int s = 0; s < kSamples; ++s)
          for (int c = 0; c < kCh; ++c) {
            const double tt = (s - 125) / kMatFs;
            const double ssvep = s >= 125 ? 0.4 * (1 + 0.2 * c) * std::sin(2 * std::numbers::pi * freqs[t] * tt + t) : 0.0;
            // MATLAB column-major: c fastest, then s, t, b.
            v[static_cast<std::size_t>(((b * kTargets + t) * kSamples + s) * kCh + c)] = ssvep + noise(rng);
          }
    mat_t* mat = Mat_CreateVer(path_.c_str(), nullptr, MAT_FT_MAT5);
    ASSERT_NE(mat, nullptr);
    std::size_t dims[4] = {kCh, kSamples, kTargets, kBlocks};
    matvar_t* var = Mat_VarCreate("data", MAT_C_DOUBLE, MAT_T_DOUBLE, 4, dims, v.data(), 0);
    ASSERT_NE(var, nullptr);
    ASSERT_EQ(Mat_VarWrite(mat, var, MAT_COMPRESSION_NONE), 0);
    Mat_VarFree(var);
    Mat_Close(mat);
  }
  void TearDown() override { fs::remove(path_); }

  EvalOptions options() const {
    EvalOptions o = plain_protocol(path_);
    o.mat.frequencies_hz = freqs;
    o.mat.srate_hz = kMatFs;
    o.mat.onset_sample = 125;
    o.offset_s = 0.0;
    o.window_s = 1.0;
    o.bandpass = BandSpec{6.0, 90.0, 4};
    return o;
  }
  fs::path path_;
};

TEST_F(MatDataset, Cca_ScoresEveryEpochOfTheFile) {
  const EvalResult r = evaluate(options());
  ASSERT_EQ(r.subjects.size(), 1u);
  EXPECT_EQ(r.subjects[0].n, kTargets * kBlocks);
  EXPECT_GE(r.subjects[0].accuracy, 0.9);
  EXPECT_EQ(r.frequencies_hz, freqs);
}

TEST_F(MatDataset, Etrca_LeavesOneBlockOut) {
  EvalOptions o = options();
  o.method = Method::etrca;
  o.window_s = 0.5;
  const EvalResult r = evaluate(o);
  EXPECT_EQ(r.subjects[0].n, kTargets * kBlocks);
  EXPECT_GE(r.subjects[0].accuracy, 0.9);
}

TEST_F(MatDataset, ChannelSelection_AndWindowPastTheEpoch_AreChecked) {
  EvalOptions o = options();
  o.mat.channels = {1, 3, 5};
  EXPECT_EQ(evaluate(o).subjects[0].n, kTargets * kBlocks);
  o.mat.channels = {0};
  EXPECT_THROW(evaluate(o), reach::InvalidArgument);
  o = options();
  o.window_s = 2.0;  // only 1.5 s after the onset
  EXPECT_THROW(evaluate(o), reach::InvalidArgument);
  o = options();
  o.mat.frequencies_hz = {8.0, 10.0};  // 4 targets in the file
  try {
    evaluate(o);
    ADD_FAILURE() << "two frequencies for four targets were accepted";
  } catch (const reach::InvalidArgument& e) {
    EXPECT_EQ(e.param(), "--mat-frequencies") << e.what();
    EXPECT_NE(std::string(e.what()).find("4 targets"), std::string::npos) << e.what();
  }
}

TEST_F(MatDataset, Output_NamesTheFilesClassesScopeAndSubject) {
  const EvalResult r = evaluate(options());
  const auto j = nlohmann::json::parse(to_json(r));
  EXPECT_EQ(j["classes"], nlohmann::json({"8Hz", "10Hz", "12Hz", "15Hz"}));
  EXPECT_EQ(j["preprocessing"]["scope"], "epoch");
  const std::string stem = path_.stem().string();
  EXPECT_EQ(j["subjects"][0]["subject"], stem);
  const std::string table = to_table(r);
  EXPECT_NE(table.find("filtering per epoch"), std::string::npos) << table;
  EXPECT_NE(table.find("\n" + stem + " "), std::string::npos) << table;
  EXPECT_EQ(table.find("\nS" + stem), std::string::npos) << table;
}

}  // namespace
