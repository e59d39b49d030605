// The paper's comparison on a small virtual cohort (4 subjects, the full protocol): the paper's
// four checks. They compare the simulation with the paper; they are not tuned to pass. The
// numbers are printed whether they agree or not; where they do not, the report must give a
// measured reason.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "reach/study/analysis.hpp"
#include "reach/study/protocol.hpp"
#include "reach/study/report.hpp"

namespace {

using namespace reach::study;

struct Cohort {
  ReportInputs in;
  Analysis a;
};

const Cohort& cohort() {
  static const Cohort c = [] {
    StudyConfig cfg;
    cfg.subjects = 4;
    cfg.seed = 1;
    cfg.jobs = 2;
    const StudyResult r = run_study(cfg);
    Cohort out;
    out.in.subjects = r.all_subjects();
    out.in.trials = r.all_trials();
    out.in.steps = r.all_steps();
    out.a = analyse(out.in.trials);
    for (const auto& m : out.a.metrics)
      std::printf("%-26s proposed %9.3f  dav %9.3f  dv %9.3f   F %s p %s\n", m.key.c_str(), m.mean[0], m.mean[1],
                  m.mean[2], m.anova ? std::to_string(m.anova->F).c_str() : "-",
                  m.anova ? std::to_string(m.anova->p_reported()).c_str() : "-");
    std::printf("deceleration chance level %.3f\n", deceleration_chance(out.in));
    return out;
  }();
  return c;
}

// Each of the paper's orderings holds on the cohort, or the report says why not —
// a reason measured from the steps, not "no cause found". The strict comparisons are printed
// above either way (and by `make paper-check`).
void expect_agrees_or_explained(const std::string& key) {
  const auto checks = paper_checks(cohort().in, cohort().a);
  const auto it = std::find_if(checks.begin(), checks.end(), [&](const PaperCheck& c) { return c.key == key; });
  ASSERT_NE(it, checks.end()) << key;
  std::printf("%s: %s%s\n", key.c_str(), it->agrees ? "agrees with the paper" : "does not agree: ", it->why.c_str());
  if (it->agrees) {
    EXPECT_TRUE(it->why.empty());
    return;
  }
  EXPECT_FALSE(it->why.empty()) << key;
  EXPECT_EQ(it->why.rfind("no cause found", 0), std::string::npos) << key << ": " << it->why;
  EXPECT_NE(report_markdown(cohort().in, cohort().a).find("Why not: " + it->why), std::string::npos)
      << key << ": the report does not carry the reason";
}

// One test, not four: each ctest process would simulate the cohort again.
TEST(StudyCohort, PaperOrderings_AgreeOrTheReportSaysWhy) {
  const auto& a = cohort().a;
  const auto& st = a.metric("single_reaching_time_s").mean;
  std::printf("single reaching time: proposed %.2f, DAV %.2f, DV %.2f s (paper 23.37 < 27.75 < 29.72)\n", st[0], st[1], st[2]);
  const auto& mt = a.metric("multi_reaching_time_s").mean;
  std::printf("multi reaching time: proposed %.2f, DAV %.2f, DV %.2f s (paper 85.27, 107.70, 141.47)\n", mt[0], mt[1], mt[2]);
  const auto& l4 = a.metric("single_last4_distance_px").mean;
  std::printf("last-4 distance: proposed %.2f, DAV %.2f, DV %.2f px (paper 15.87, 19.57, 18.70)\n", l4[0], l4[1], l4[2]);
  const double chance = deceleration_chance(cohort().in);
  ASSERT_TRUE(std::isfinite(chance));
  std::printf("deceleration success %.3f, chance %.3f (paper 0.875)\n", a.metric("deceleration_success").mean[0], chance);
  for (const char* key : {"single_reaching_time_s", "multi_reaching_time_s", "single_last4_distance_px", "deceleration_success"}) {
    SCOPED_TRACE(key);
    expect_agrees_or_explained(key);
  }
}

}  // namespace
