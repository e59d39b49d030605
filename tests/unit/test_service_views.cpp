// GET /results/summary's running sums (the summary does not hold every trial).
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "reach/service/views.hpp"

namespace {

using nlohmann::json;
using reach::service::ResultsSummary;

reach::db::Trial trial(const char* method, const char* task, const char* status, json metrics) {
  reach::db::Trial t;
  t.method = method;
  t.task = task;
  t.status = status;
  t.metrics = std::move(metrics);
  return t;
}

TEST(ResultsSummary, MeansOverHitsOrEndedTrials_RunningAndAbortedIgnored_NullWithoutValues) {
  ResultsSummary s;
  s.add(trial("proposed", "single", "hit",
              {{"reaching_time_s", 10.0}, {"deceleration_success", true}, {"final_distance_px", 20.0},
               {"last4_distance_px", 18.0}, {"tracking_error_mean_mm", 1.0}}));
  s.add(trial("proposed", "single", "hit",
              {{"reaching_time_s", 20.0}, {"deceleration_success", false}, {"final_distance_px", 10.0},
               {"last4_distance_px", 12.0}, {"tracking_error_mean_mm", 3.0}}));
  s.add(trial("proposed", "single", "failed",
              {{"reaching_time_s", nullptr}, {"deceleration_success", nullptr}, {"final_distance_px", 90.0},
               {"last4_distance_px", 60.0}, {"tracking_error_mean_mm", 2.0}}));
  s.add(trial("proposed", "single", "running", nullptr));
  s.add(trial("proposed", "single", "aborted", {{"reaching_time_s", 1.0}}));
  s.add(trial("dv", "multi", "failed", {{"final_distance_px", 40.0}}));
  const json m = s.methods();
  const json& ps = m.at("proposed").at("single");
  EXPECT_EQ(ps.at("n_trials"), 3);
  EXPECT_EQ(ps.at("n_hits"), 2);
  EXPECT_EQ(ps.at("failures"), 1);
  EXPECT_DOUBLE_EQ(ps.at("reaching_time_s").get<double>(), 15.0);     // hits only
  EXPECT_DOUBLE_EQ(ps.at("deceleration_success").get<double>(), 0.5);  // booleans as 1 / 0
  EXPECT_DOUBLE_EQ(ps.at("final_distance_px").get<double>(), 40.0);    // hits and failures
  EXPECT_DOUBLE_EQ(ps.at("tracking_error_mean_mm").get<double>(), 2.0);
  const json& dm = m.at("dv").at("multi");
  EXPECT_EQ(dm.at("n_trials"), 1);
  EXPECT_TRUE(dm.at("reaching_time_s").is_null());
  EXPECT_TRUE(dm.at("last4_distance_px").is_null());
  EXPECT_EQ(m.at("dav").at("single").at("n_trials"), 0);  // every method and task is present
}

}  // namespace
