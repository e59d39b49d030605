// The offline evaluation on the real human recordings of shared/data/ssvep-exo-kalunga2016
// reproduces the published numbers (the data set's README): the authors' CCA column per
// subject, the plain-CCA table, FBCCA ≥ CCA, and trained template methods at chance on
// free-running LED stimulation.
#include <array>
#include <cstdio>
#include <map>

#include <gtest/gtest.h>

#include "reach/eval/offline_eval.hpp"
#include "test_data.hpp"

namespace {

using reach::eval::EvalOptions;
using reach::eval::EvalResult;
using reach::eval::Method;

EvalResult run(EvalOptions o) {
  o.dataset = reach::testing::exo_dataset_dir();
  return reach::eval::evaluate(o);
}

EvalOptions plain(double offset_s, double window_s, Method m = Method::cca) {
  EvalOptions o = reach::eval::plain_protocol(reach::testing::exo_dataset_dir());
  o.offset_s = offset_s;
  o.window_s = window_s;
  o.method = m;
  return o;
}

TEST(PublishedAccuracy, Lin2007Cca_EverySubjectMatchesThePublishedCount) {
  REACH_REQUIRE_EXO_DATASET();
  // Lin (CCA) column: S1..S9 = 91.67, 45.83, 100, 97.92, 83.33, 77.08, 98.61, 97.92, 91.67 %
  // of 48 trials (72 for S7, whose three sessions include the duplicate one).
  const std::map<std::string, std::pair<int, int>> published = {
      {"01", {44, 48}}, {"02", {22, 48}}, {"03", {48, 48}}, {"04", {47, 48}}, {"05", {40, 48}},
      {"06", {37, 48}}, {"07", {71, 72}}, {"08", {47, 48}}, {"09", {44, 48}}};
  const EvalResult r = run(reach::eval::lin2007_protocol({}));
  ASSERT_EQ(r.subjects.size(), published.size());
  for (const auto& s : r.subjects) {
    const auto [correct, n] = published.at(s.subject);
    EXPECT_EQ(s.n, n) << "S" << s.subject;
    // A difference of one trial would be acceptable; this implementation reproduces every count exactly.
    EXPECT_EQ(s.correct, correct) << "S" << s.subject << " published " << correct << "/" << n;
  }
  // Stored ITR of S1 (bits/min, T = 4 s): 16.32.
  EXPECT_NEAR(r.subjects.front().itr_bits_per_min, 16.32, 0.005);
  EXPECT_EQ(r.skipped_trials, 0);
}

TEST(PublishedAccuracy, PlainCca_ReproducesTheReadmeTableWithinOnePoint) {
  REACH_REQUIRE_EXO_DATASET();
  struct Cell { double offset_s, window_s, mean_percent; };
  const std::array<Cell, 6> table{{{0.14, 1, 47.5}, {0.14, 2, 59.1}, {1.0, 1, 64.9},
                                   {1.0, 2, 74.9}, {2.0, 1, 65.8}, {2.0, 2, 77.1}}};
  for (const Cell& c : table) {
    const EvalResult r = run(plain(c.offset_s, c.window_s));
    std::printf("plain CCA cue+%.2f s, %.0f s window: %.2f %% (README %.1f %%)\n", c.offset_s, c.window_s,
                100 * r.mean_accuracy, c.mean_percent);
    EXPECT_NEAR(100 * r.mean_accuracy, c.mean_percent, 1.0) << "cue+" << c.offset_s << " s, " << c.window_s << " s";
  }
}

TEST(PublishedAccuracy, Fbcca_AtLeastAsAccurateAsCcaAtOneAndTwoSecondWindows) {
  REACH_REQUIRE_EXO_DATASET();
  for (double offset : {1.0, 2.0})
    for (double window : {1.0, 2.0}) {
      const double cca = run(plain(offset, window)).mean_accuracy;
      const double fbcca = run(plain(offset, window, Method::fbcca)).mean_accuracy;
      std::printf("cue+%.1f s, %.0f s window: CCA %.2f %%, FBCCA %.2f %%\n", offset, window, 100 * cca, 100 * fbcca);
      EXPECT_GE(fbcca, cca) << "cue+" << offset << " s, " << window << " s";
    }
  // Reference run of the data set's README: FBCCA 86.5 % at cue + 2 s, 2 s windows.
  EXPECT_NEAR(100 * run(plain(2.0, 2.0, Method::fbcca)).mean_accuracy, 86.5, 1.0);
}

TEST(PublishedAccuracy, CausalFiltering_CostsLittleAgainstZeroPhase) {
  REACH_REQUIRE_EXO_DATASET();
  EvalOptions o = plain(2.0, 2.0);
  const double zero_phase = run(o).mean_accuracy;
  o.filtering = reach::eval::Filtering::causal;
  const double causal = run(o).mean_accuracy;
  std::printf("plain CCA cue+2 s, 2 s: zero-phase %.2f %%, causal %.2f %%\n", 100 * zero_phase, 100 * causal);
  EXPECT_GT(causal, 0.70);
  EXPECT_NEAR(causal, zero_phase, 0.03);
}

TEST(PublishedAccuracy, TemplateMethods_AtChanceOnFreeRunningLeds) {
  REACH_REQUIRE_EXO_DATASET();
  // The LEDs flicker freely, so trial-averaged templates cancel out (README "Phase locking").
  const double cca = run(plain(2.0, 2.0)).mean_accuracy;
  for (Method m : {Method::trca, Method::etrca}) {
    const double acc = run(plain(2.0, 2.0, m)).mean_accuracy;
    std::printf("%s cue+2 s, 2 s, leave-one-session-out: %.2f %% (CCA %.2f %%)\n", reach::eval::to_string(m).c_str(),
                100 * acc, 100 * cca);
    EXPECT_LT(acc, 0.45) << "3 classes: chance is 33 %";
    EXPECT_LT(acc, cca - 0.2);
  }
}

TEST(PublishedAccuracy, DroppingTheDuplicateSession_LeavesSubject7With48Trials) {
  REACH_REQUIRE_EXO_DATASET();
  EvalOptions o = reach::eval::lin2007_protocol({});
  o.subjects = {"07"};
  o.drop_duplicates = true;
  const EvalResult r = run(o);
  ASSERT_EQ(r.subjects.size(), 1u);
  EXPECT_EQ(r.subjects[0].n, 48);
  EXPECT_EQ(r.subjects[0].correct, 47);  // README: "Without the duplicate session, S7 is 47/48."
}

}  // namespace
