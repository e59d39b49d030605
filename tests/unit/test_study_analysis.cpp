// The analysis from a hand-made table of trials (what a database of real sessions would give):
// per-subject metric definitions, listwise exclusion, CSV round trip, report and JSON shape.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "reach/core/errors.hpp"
#include "reach/study/analysis.hpp"
#include "reach/study/protocol.hpp"
#include "reach/study/report.hpp"

namespace {

using namespace reach::study;

TrialRow row(const std::string& subject, const std::string& method, const std::string& task, int trial, int attempt,
             const std::string& status, std::optional<double> time, double final_d, double last4,
             std::optional<bool> decel = std::nullopt, double te_mm = 1.0) {
  TrialRow r;
  r.subject = subject;
  r.method = method;
  r.task = task;
  r.trial_index = trial;
  r.attempt = attempt;
  r.status = status;
  r.reaching_time_s = time;
  r.final_distance_px = final_d;
  r.last4_distance_px = last4;
  r.deceleration_success = decel;
  r.failures = attempt;
  r.tracking_error_mean_mm = te_mm;
  r.tracking_error_mean_norm = te_mm / 927.2;
  return r;
}

// Three subjects; subject B's multi-target trial with DV fails.
std::vector<TrialRow> table() {
  std::vector<TrialRow> t;
  const double scale[] = {1.0, 1.2, 0.9};
  const char* subjects[] = {"A", "B", "C"};
  for (int s = 0; s < 3; ++s)
    for (const auto& [m, base] : std::vector<std::pair<std::string, double>>{{"proposed", 20}, {"dav", 25}, {"dv", 28}}) {
      const double k = scale[s];
      // target 0: failed then hit; target 1: hit
      t.push_back(row(subjects[s], m, "single", 0, 0, "failed", std::nullopt, 90, 80, false));
      t.push_back(row(subjects[s], m, "single", 0, 1, "hit", base * k, 10, 12, m == "proposed"));
      t.push_back(row(subjects[s], m, "single", 1, 0, "hit", (base + 2) * k, 14, 16, false));
      const bool miss = s == 1 && m == "dv";
      t.push_back(row(subjects[s], m, "multi", 0, 0, miss ? "failed" : "hit", miss ? std::nullopt : std::optional(4 * base * k), 20, 22));
    }
  t.push_back(row("C", "dv", "single", 2, 0, "aborted", std::nullopt, 0, 0));
  return t;
}

TEST(StudyAnalysis, PerSubjectValues_FollowTheMetricDefinitions) {
  const Analysis a = analyse(table());
  ASSERT_EQ(a.subjects, (std::vector<std::string>{"A", "B", "C"}));
  EXPECT_EQ(a.n_aborted, 1);
  const auto& rt = a.metric("single_reaching_time_s");
  EXPECT_DOUBLE_EQ(rt.values(0, 0), 21.0);            // mean of the hits 20 and 22
  EXPECT_DOUBLE_EQ(rt.values(1, 1), (25 + 27) * 1.2 / 2);
  // Final attempts only: target 0's hit (12) and target 1 (16); the failed try (80) is not one.
  EXPECT_DOUBLE_EQ(a.metric("single_last4_distance_px").values(2, 2), 14.0);
  EXPECT_DOUBLE_EQ(a.metric("single_final_distance_px").values(0, 0), 12.0);
  EXPECT_DOUBLE_EQ(a.metric("failures").values(0, 1), 1.0);
  EXPECT_DOUBLE_EQ(a.metric("deceleration_success").values(0, 0), 0.5);  // 1 of 2 hits
  EXPECT_DOUBLE_EQ(a.metric("deceleration_success").values(0, 2), 0.0);
  EXPECT_DOUBLE_EQ(a.metric("tracking_error_mm").mean[0], 1.0);
}

TEST(StudyAnalysis, FailedMultiTargetTrial_CountsAsTheTimeLimit) {
  // Leaving it out would make the method that fails most look fastest.
  // The Analysis must outlive mrt: metric() returns a reference into it (ASan use-after-free).
  const Analysis a = analyse(table());
  const auto& mrt = a.metric("multi_reaching_time_s");
  EXPECT_DOUBLE_EQ(mrt.values(1, 2), 200.0);
  EXPECT_EQ(mrt.n_complete, 3);
  EXPECT_DOUBLE_EQ(mrt.mean[2], (4 * 28 * 1.0 + 200.0 + 4 * 28 * 0.9) / 3);
  AnalysisParams p;
  p.multi_time_limit_s = 150.0;
  EXPECT_DOUBLE_EQ(analyse(table(), p).metric("multi_reaching_time_s").values(1, 2), 150.0);
}

TEST(StudyAnalysis, SubjectWithoutAValue_IsLeftOutOfThatMetricsTestsOnly) {
  auto t = table();
  std::erase_if(t, [](const TrialRow& r) { return r.subject == "B" && r.method == "dv" && r.task == "multi"; });
  const Analysis a = analyse(t);
  const auto& mrt = a.metric("multi_reaching_time_s");
  EXPECT_TRUE(std::isnan(mrt.values(1, 2)));
  EXPECT_EQ(mrt.n_complete, 2);
  ASSERT_TRUE(mrt.anova);
  EXPECT_EQ(mrt.anova->n, 2);
  EXPECT_DOUBLE_EQ(mrt.mean[2], (4 * 28 * 1.0 + 4 * 28 * 0.9) / 2);  // the mean uses who has a value
  EXPECT_EQ(a.metric("single_reaching_time_s").anova->n, 3);
  EXPECT_EQ(a.metric("single_reaching_time_s").pairwise.size(), 3u);
}

TEST(StudyAnalysis, EmptyTableOrUnknownMethod_Throws) {
  EXPECT_THROW(analyse({}), reach::InvalidArgument);
  auto t = table();
  t[0].method = "telepathy";
  EXPECT_THROW(analyse(t), reach::InvalidArgument);
  EXPECT_THROW(analyse(table()).metric("nope"), reach::InvalidArgument);
}

TEST(StudyAnalysis, TrialsCsv_RoundTripsBitForBit) {
  auto t = table();
  t[1].reaching_time_s = 0.1 + 0.2;  // not representable in few digits
  std::ostringstream out;
  write_trials_csv(out, t);
  std::istringstream in(out.str());
  const auto back = read_trials_csv(in);
  ASSERT_EQ(back.size(), t.size());
  std::ostringstream again;
  write_trials_csv(again, back);
  EXPECT_EQ(again.str(), out.str());
  EXPECT_EQ(*back[1].reaching_time_s, 0.1 + 0.2);
  EXPECT_FALSE(back[0].reaching_time_s.has_value());
  EXPECT_EQ(back[1].deceleration_success, std::optional<bool>(true));
}

TEST(StudyAnalysis, TrialsCsv_BadCellNamesItsLine) {
  std::istringstream in(
      "subject,method,task,trial_index,attempt,status,reaching_time_s,final_distance_px,last4_distance_px\n"
      "A,dv,single,0,0,hit,12.5,3,4\n"
      "A,dv,single,1,0,hit,abc,3,4\n");
  try {
    read_trials_csv(in);
    FAIL() << "no error";
  } catch (const reach::DataError& e) {
    EXPECT_NE(std::string(e.what()).find("line 3"), std::string::npos) << e.what();
  }
  std::istringstream missing("subject,method\nA,dv\n");
  EXPECT_THROW(read_trials_csv(missing), reach::DataError);
}

TEST(StudyAnalysis, SummaryJson_HasTheIssueShape) {
  const nlohmann::json j = summary_json(analyse(table()), 12.5);
  ASSERT_EQ(j.size(), 3u);
  EXPECT_EQ(j["wall_s"], 12.5);
  for (const char* m : {"proposed", "dav", "dv"}) {
    ASSERT_TRUE(j["methods"].contains(m));
    EXPECT_EQ(j["methods"][m].size(), 8u);
    const double d = j["methods"][m]["deceleration_success"];
    EXPECT_GE(d, 0.0);
    EXPECT_LE(d, 1.0);
  }
  EXPECT_EQ(j["methods"]["proposed"]["single_reaching_time_s"], (21.0 + 25.2 + 18.9) / 3);
  EXPECT_EQ(j["anova"].size(), 8u);
  EXPECT_TRUE(j["anova"]["single_reaching_time_s"]["F"].is_number());
}

TEST(StudyAnalysis, Report_FromTrialsOnly_WritesTablesAndFigures) {
  ReportInputs in;
  in.trials = table();
  const Analysis a = analyse(in.trials);
  const auto dir = std::filesystem::temp_directory_path() / ("reach_study_report_" + std::to_string(::getpid()));
  write_report(dir.string(), in, a);
  std::ifstream f(dir / "report.md");
  std::stringstream md;
  md << f.rdbuf();
  EXPECT_NE(md.str().find("Table I"), std::string::npos);
  EXPECT_NE(md.str().find("Repeated-measures ANOVA"), std::string::npos);
  EXPECT_NE(md.str().find("23.37"), std::string::npos);  // the paper beside ours
  EXPECT_NE(md.str().find("(figures/fig10_metrics.svg)"), std::string::npos);
  EXPECT_TRUE(std::filesystem::exists(dir / "figures" / "fig10_metrics.svg"));
  EXPECT_FALSE(std::filesystem::exists(dir / "figures" / "fig7_trajectories.svg"));  // no steps given
  std::filesystem::remove_all(dir);
}

TEST(StudyProtocol, MethodOrders_AreAWilliamsDesignOverSixSubjects) {
  for (std::uint64_t seed : {1ull, 2ull, 99ull}) {
    int position_count[3][3] = {};
    for (int i = 0; i < 6; ++i) {
      const auto o = method_order(seed, i);
      for (int p = 0; p < 3; ++p) ++position_count[static_cast<int>(o[p] == reach::core::ControlMethod::proposed ? 0 : o[p] == reach::core::ControlMethod::dav ? 1 : 2)][p];
    }
    for (auto& m : position_count)
      for (int p = 0; p < 3; ++p) EXPECT_EQ(m[p], 2) << "seed " << seed;
  }
  EXPECT_EQ(method_order(5, 1), method_order(5, 7));
}

}  // namespace
