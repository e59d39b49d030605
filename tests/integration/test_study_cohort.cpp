// The paper's comparison on a small virtual cohort (4 subjects, the full protocol): the checks
// of issue 8 §4. They compare the simulation with the paper; they are not tuned to pass. The
// numbers are printed whether they pass or not.
#include <cstdio>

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

TEST(StudyCohort, SingleTargetReachingTime_ProposedBelowDavBelowDv) {
  const auto& m = cohort().a.metric("single_reaching_time_s").mean;
  EXPECT_LT(m[0], m[1]) << "proposed " << m[0] << " s vs DAV " << m[1] << " s";
  EXPECT_LT(m[1], m[2]) << "DAV " << m[1] << " s vs DV " << m[2] << " s";
}

TEST(StudyCohort, MultiTargetReachingTime_ProposedShortest) {
  const auto& m = cohort().a.metric("multi_reaching_time_s").mean;
  EXPECT_LT(m[0], m[1]) << "proposed " << m[0] << " s vs DAV " << m[1] << " s";
  EXPECT_LT(m[0], m[2]) << "proposed " << m[0] << " s vs DV " << m[2] << " s";
}

TEST(StudyCohort, LastFourDistance_ProposedSmallest) {
  const auto& m = cohort().a.metric("single_last4_distance_px").mean;
  EXPECT_LT(m[0], m[1]) << "proposed " << m[0] << " px vs DAV " << m[1] << " px";
  EXPECT_LT(m[0], m[2]) << "proposed " << m[0] << " px vs DV " << m[2] << " px";
}

TEST(StudyCohort, DecelerationSuccess_WellAboveChance) {
  const double d = cohort().a.metric("deceleration_success").mean[0];
  const double chance = deceleration_chance(cohort().in);
  ASSERT_TRUE(std::isfinite(chance));
  EXPECT_GT(d, 2 * chance) << "success " << d << ", chance " << chance;
  EXPECT_GT(d, 0.5) << "success " << d;
}

}  // namespace
