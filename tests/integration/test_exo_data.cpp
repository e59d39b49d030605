// The real exo data set (shared/data/ssvep-exo-kalunga2016): layout, duplicate, and the
// original GDF read through libbiosig against its float32 copy.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "reach/eeg/biosig_reader.hpp"
#include "reach/eeg/exo_dataset.hpp"
#include "test_data.hpp"

using namespace reach::eeg;

namespace {

constexpr const char* kGdfSession = "sub-01_2012-07-06_19-02-16";

const ExoSession& session_named(const ExoDataset& ds, const std::string& id) {
  for (const auto& s : ds.sessions())
    if (s.session_id == id) return s;
  throw std::runtime_error("no session " + id);
}

std::filesystem::path gdf_path() {
  return reach::testing::exo_dataset_dir() / "original" / (std::string(kGdfSession) + ".gdf");
}

TEST(ExoData, Open_Has19Sessions608TrialsAnd152PerCode) {
  REACH_REQUIRE_EXO_DATASET();
  const ExoDataset ds = ExoDataset::open(reach::testing::exo_dataset_dir());
  EXPECT_EQ(ds.sessions().size(), 19u);
  std::size_t n_trials = 0;
  std::map<int, int> per_code;
  for (const auto& s : ds.sessions()) {
    EXPECT_EQ(s.trials.size(), 32u) << s.session_id;
    EXPECT_EQ(s.n_channels, 8) << s.session_id;
    EXPECT_TRUE(s.file.is_absolute()) << s.file;
    n_trials += s.trials.size();
    for (const auto& t : s.trials) ++per_code[t.code];
  }
  EXPECT_EQ(n_trials, 608u);
  EXPECT_EQ(per_code, (std::map<int, int>{{1, 152}, {2, 152}, {3, 152}, {4, 152}}));
  EXPECT_EQ(ds.subjects(),
            (std::vector<std::string>{"01", "02", "03", "04", "05", "06", "07", "08", "09"}));
  EXPECT_EQ(ds.sessions_of("07").size(), 3u);
}

TEST(ExoData, EverySession_LoadsWithTheShapeOfSessionsCsvAndItsCues) {
  REACH_REQUIRE_EXO_DATASET();
  const ExoDataset ds = ExoDataset::open(reach::testing::exo_dataset_dir());
  for (const auto& s : ds.sessions()) {
    SCOPED_TRACE(s.session_id);
    const Recording rec = ds.load(s);
    EXPECT_EQ(rec.n_samples(), s.n_samples);
    EXPECT_EQ(rec.n_channels(), 8);
    EXPECT_EQ(rec.srate_hz, 256.0);
    EXPECT_EQ(rec.channel_names, ExoDataset::channel_names());
    ASSERT_EQ(rec.events.size(), s.trials.size());
    for (std::size_t k = 0; k < s.trials.size(); ++k) {
      EXPECT_EQ(rec.events[k].sample, s.trials[k].cue_index);
      EXPECT_EQ(rec.events[k].code, s.trials[k].code);
      EXPECT_EQ(rec.events[k].label, s.trials[k].label);
    }
  }
}

TEST(ExoData, DuplicateSession_IsFlaggedAndRepeatsSub03) {
  REACH_REQUIRE_EXO_DATASET();
  const ExoDataset ds = ExoDataset::open(reach::testing::exo_dataset_dir());
  int n_duplicates = 0;
  for (const auto& s : ds.sessions()) n_duplicates += s.duplicate ? 1 : 0;
  EXPECT_EQ(n_duplicates, 1);
  const ExoSession& dup = session_named(ds, "sub-07_2012-07-11_15-33-08");
  const ExoSession& orig = session_named(ds, "sub-03_2012-07-11_15-33-08");
  EXPECT_TRUE(dup.duplicate);
  EXPECT_FALSE(orig.duplicate);
  EXPECT_EQ(dup.note.rfind("DUPLICATE", 0), 0u) << dup.note;

  const Recording a = ds.load(dup), b = ds.load(orig);
  ASSERT_EQ(a.n_samples(), b.n_samples());
  EXPECT_TRUE(a.data == b.data);
  ASSERT_EQ(a.events.size(), b.events.size());
  for (std::size_t k = 0; k < a.events.size(); ++k) {
    EXPECT_EQ(a.events[k].sample, b.events[k].sample);
    EXPECT_EQ(a.events[k].code, b.events[k].code);
  }
}

TEST(ExoData, Gdf_Reads8ChannelsAt256HzWith57024SamplesAnd98Events) {
  REACH_REQUIRE_EXO_DATASET();
  const Recording gdf = read_biosig(gdf_path());
  EXPECT_EQ(gdf.n_channels(), 8);
  EXPECT_EQ(gdf.srate_hz, 256.0);
  EXPECT_EQ(gdf.n_samples(), 57024);
  EXPECT_EQ(gdf.channel_names, ExoDataset::channel_names());  // same order as the f32 files
  ASSERT_EQ(gdf.events.size(), 98u);
  EXPECT_EQ(gdf.events.front().code, openvibe::kExperimentStart);
  EXPECT_EQ(gdf.events.front().label, "ExperimentStart");
  // ExperimentStop lies past the last sample (MNE drops it; read_biosig keeps it).
  EXPECT_EQ(gdf.events.back().code, openvibe::kExperimentStop);
  EXPECT_GE(gdf.events.back().sample, gdf.n_samples());
}

TEST(ExoData, Gdf_ReadingPrintsNothingOnStdout) {
  REACH_REQUIRE_EXO_DATASET();
  // libbiosig warns about this GDF v1 file on stdout; read_biosig sends that to stderr.
  ::testing::internal::CaptureStdout();
  const Recording gdf = read_biosig(gdf_path());
  const std::string out = ::testing::internal::GetCapturedStdout();
  EXPECT_EQ(out, "");
  EXPECT_EQ(gdf.n_samples(), 57024);
}

// Scale relation: libbiosig returns the GDF samples in µV (the header's unit) and these numbers,
// rounded to float32, are exactly the f32 copy: f32 == float(gdf), scale factor 1. (MNE reads
// the GDF in V, i.e. µV × 1e-6, hence the README's "GDF values × 1e6 as MNE reads the GDF".)
TEST(ExoData, Gdf_SamplesEqualTheF32CopyRoundedToFloat32) {
  REACH_REQUIRE_EXO_DATASET();
  const ExoDataset ds = ExoDataset::open(reach::testing::exo_dataset_dir());
  const Recording f32 = ds.load(session_named(ds, kGdfSession));
  const Recording gdf = read_biosig(gdf_path());
  ASSERT_EQ(gdf.data.rows(), f32.data.rows());
  ASSERT_EQ(gdf.data.cols(), f32.data.cols());
  long mismatches = 0;
  double max_rel = 0.0;
  for (Eigen::Index s = 0; s < gdf.data.cols(); ++s)
    for (Eigen::Index c = 0; c < gdf.data.rows(); ++c) {
      if (static_cast<double>(static_cast<float>(gdf.data(c, s))) != f32.data(c, s)) ++mismatches;
      if (f32.data(c, s) != 0.0)
        max_rel = std::max(max_rel, std::abs(gdf.data(c, s) - f32.data(c, s)) / std::abs(f32.data(c, s)));
    }
  EXPECT_EQ(mismatches, 0);
  EXPECT_LE(max_rel, std::ldexp(1.0, -24));  // at most half a float32 ulp apart
  EXPECT_GT(gdf.data.cwiseAbs().maxCoeff(), 1e-3);  // the values are ~1e-2, not ~1e-8 or ~1e4
  EXPECT_LT(gdf.data.cwiseAbs().maxCoeff(), 1.0);
}

TEST(ExoData, Gdf_VisualStimulationStartsAreTheTrialCues) {
  REACH_REQUIRE_EXO_DATASET();
  const ExoDataset ds = ExoDataset::open(reach::testing::exo_dataset_dir());
  const ExoSession& s = session_named(ds, kGdfSession);
  const Recording gdf = read_biosig(gdf_path());
  std::vector<std::int64_t> starts;
  for (const auto& e : gdf.events)
    if (e.code == openvibe::kVisualStimulationStart) {
      starts.push_back(e.sample);
      EXPECT_EQ(e.label, "VisualStimulationStart");
    }
  std::vector<std::int64_t> cues;
  for (const auto& t : s.trials) cues.push_back(t.cue_index);
  ASSERT_EQ(starts.size(), 32u);
  EXPECT_EQ(starts, cues);  // biosig POS is 0-based like cue_index
  EXPECT_EQ(starts.front(), 3964);
}

TEST(ExoData, Gdf_LabelEventsMapToTheTrialCodes) {
  REACH_REQUIRE_EXO_DATASET();
  const ExoDataset ds = ExoDataset::open(reach::testing::exo_dataset_dir());
  const ExoSession& s = session_named(ds, kGdfSession);
  const Recording gdf = read_biosig(gdf_path());
  std::vector<const Event*> labels;
  for (const auto& e : gdf.events)
    if (e.code >= openvibe::kLabel00 && e.code <= openvibe::kLabel00 + 3) labels.push_back(&e);
  ASSERT_EQ(labels.size(), s.trials.size());
  const auto label_to_cue = static_cast<std::int64_t>(std::lround(s.label_to_cue_s * 256.0));
  for (std::size_t k = 0; k < labels.size(); ++k) {
    const int label_index = labels[k]->code - openvibe::kLabel00;
    EXPECT_EQ(label_index + 1, s.trials[k].code) << "trial " << k;  // Label_0k -> code k+1
    EXPECT_EQ(labels[k]->label, "Label_0" + std::to_string(label_index));
    EXPECT_EQ(labels[k]->sample + label_to_cue, s.trials[k].cue_index) << "trial " << k;
  }
}

}  // namespace
