// The pure parts of the session module: trial metrics from hand-made steps, target drawing,
// configuration checks and the names.
#include <gtest/gtest.h>

#include "reach/core/errors.hpp"
#include "reach/task/session.hpp"

namespace {

using namespace reach;
using namespace reach::task;

core::Step step(double t, Eigen::Vector2d cursor, Eigen::Vector2d target, double speed, double te_mm) {
  core::Step s;
  s.t_s = t;
  s.cls = 1;
  s.cursor_x_px = cursor.x();
  s.cursor_y_px = cursor.y();
  s.target_x_px = target.x();
  s.target_y_px = target.y();
  s.speed_px_s = speed;
  s.tracking_error_mm = te_mm;
  return s;
}

TEST(TaskMetrics, HitTrial_ReachingTimeIsTheLastStep_DistancesToTheTarget) {
  const Eigen::Vector2d tg(100, 100);
  std::vector<core::Step> steps{step(0.5, {160, 100}, tg, 30, 1.0), step(1.0, {120, 100}, tg, 20, 2.0),
                                step(1.5, {110, 100}, tg, 20, 3.0), step(2.0, {100, 110}, tg, 20, 4.0),
                                step(2.5, {100, 104}, tg, 20, 6.0)};
  const TrialMetrics m = compute_metrics(steps, "hit", 25.0, 1000.0, 1);
  EXPECT_EQ(m.status, "hit");
  ASSERT_TRUE(m.reaching_time_s.has_value());
  EXPECT_DOUBLE_EQ(*m.reaching_time_s, 2.5);
  EXPECT_DOUBLE_EQ(m.final_distance_px, 4.0);
  EXPECT_DOUBLE_EQ(m.last4_distance_px, (20.0 + 10.0 + 10.0 + 4.0) / 4);
  ASSERT_TRUE(m.deceleration_success.has_value());
  EXPECT_TRUE(*m.deceleration_success);  // the first step (30 px/s) is not among the last 4
  EXPECT_EQ(m.failures, 1);
  EXPECT_EQ(m.targets_hit, 1);
  EXPECT_EQ(m.n_steps, 5);
  EXPECT_DOUBLE_EQ(m.tracking_error_mean_mm, 16.0 / 5);
  EXPECT_DOUBLE_EQ(m.tracking_error_final_mm, 6.0);
  EXPECT_DOUBLE_EQ(m.tracking_error_final_norm, 0.006);
}

TEST(TaskMetrics, FailedTrial_HasNoReachingTime_AndOneFastStepFailsDeceleration) {
  const Eigen::Vector2d tg(0, 0);
  std::vector<core::Step> steps{step(0.5, {30, 40}, tg, 10, 0), step(1.0, {30, 40}, tg, 10, 0),
                                step(1.5, {30, 40}, tg, 25, 0), step(2.0, {6, 8}, tg, 10, 0)};
  const TrialMetrics m = compute_metrics(steps, "failed", 25.0, 1000.0, 0);
  EXPECT_FALSE(m.reaching_time_s.has_value());
  EXPECT_EQ(m.targets_hit, 0);
  EXPECT_DOUBLE_EQ(m.final_distance_px, 10.0);
  EXPECT_DOUBLE_EQ(m.last4_distance_px, (50.0 * 3 + 10.0) / 4);
  ASSERT_TRUE(m.deceleration_success.has_value());
  EXPECT_FALSE(*m.deceleration_success);  // 25 is not below v_cons = 25 (constant-speed methods never pass)
}

TEST(TaskMetrics, FewerThanFourSteps_LastFourUsesWhatThereIs_NoDecelerationVerdict) {
  const Eigen::Vector2d tg(0, 0);
  std::vector<core::Step> steps{step(0.5, {3, 4}, tg, 10, 1), step(1.0, {6, 8}, tg, 10, 3)};
  const TrialMetrics m = compute_metrics(steps, "aborted", 25.0, 1000.0, 0);
  EXPECT_DOUBLE_EQ(m.last4_distance_px, 7.5);
  EXPECT_FALSE(m.deceleration_success.has_value());
  const TrialMetrics none = compute_metrics({}, "aborted", 25.0, 1000.0, 0);
  EXPECT_EQ(none.n_steps, 0);
  EXPECT_FALSE(none.reaching_time_s.has_value());
}

TEST(TaskMetrics, MultiTarget_DistancesUseTheLastCurrentTarget_TargetChangesCountAsHits) {
  const Eigen::Vector2d a(100, 100), b(500, 300);
  std::vector<core::Step> steps{step(0.5, {100, 100}, a, 20, 0), step(1.0, {110, 100}, b, 20, 0),
                                step(1.5, {130, 100}, b, 20, 0), step(2.0, {150, 100}, b, 20, 0),
                                step(2.5, {170, 100}, b, 20, 0)};
  const TrialMetrics m = compute_metrics(steps, "failed", 25.0, 1000.0, 0);
  EXPECT_EQ(m.targets_hit, 1);
  EXPECT_DOUBLE_EQ(m.final_distance_px, (Eigen::Vector2d(170, 100) - b).norm());
  double mean = 0;
  for (int i = 1; i < 5; ++i) mean += (steps[i].cursor_px() - b).norm() / 4;
  EXPECT_DOUBLE_EQ(m.last4_distance_px, mean);
}

TEST(TaskTargets, DrawnInsideTheMarginedWorkspace_SameSeedSameTargets) {
  TaskParams p;
  core::Workspace ws;
  const auto a = draw_targets(p, 200, 7, ws);
  ASSERT_EQ(a.size(), 200u);
  double min_x = 1e9, max_x = -1e9, min_y = 1e9, max_y = -1e9;
  for (const auto& t : a) {
    ASSERT_EQ(t.size(), 1u);
    min_x = std::min(min_x, t[0].x()), max_x = std::max(max_x, t[0].x());
    min_y = std::min(min_y, t[0].y()), max_y = std::max(max_y, t[0].y());
  }
  EXPECT_GE(min_x, 25.0);
  EXPECT_LE(max_x, 1060.0 - 25.0);
  EXPECT_GE(min_y, 25.0);
  EXPECT_LE(max_y, 620.0 - 25.0);
  EXPECT_LT(min_x, 80.0);  // uniform: the corners are visited
  EXPECT_GT(max_x, 980.0);
  const auto again = draw_targets(p, 200, 7, ws);
  const auto other = draw_targets(p, 200, 8, ws);
  EXPECT_EQ(again, a);
  EXPECT_NE(other, a);
  p.kind = TaskKind::multi;
  const auto m = draw_targets(p, 3, 7, ws);
  ASSERT_EQ(m.size(), 3u);
  EXPECT_EQ(m[0].size(), 3u);
}

template <class F> std::string param_of(F&& f) {
  try {
    f();
  } catch (const InvalidArgument& e) {
    return e.param();
  }
  return "(nothing thrown)";
}

TEST(TaskConfig, InvalidFields_AreRefusedByName) {
  EXPECT_EQ(param_of([] { TaskParams p; p.step_s = 0; p.validate(); }), "step_s");
  EXPECT_EQ(param_of([] { TaskParams p; p.hit_steps = 0; p.validate(); }), "hit_steps");
  EXPECT_EQ(param_of([] { TaskParams p; p.max_attempts = 0; p.validate(); }), "max_attempts");
  EXPECT_EQ(param_of([] { TaskParams p; p.single_timeout_s = -1; p.validate(); }), "single_timeout_s");
  EXPECT_EQ(param_of([] { TaskParams p; p.max_rest_s = 1; p.validate(); }), "max_rest_s");
  EXPECT_EQ(param_of([] { SessionConfig c; c.tick_s = 1.0; c.validate(); }), "tick_s");
  EXPECT_EQ(param_of([] { SessionConfig c; c.stall_s = 0; c.validate(); }), "stall_s");
  EXPECT_EQ(param_of([] { SessionConfig c; c.state_rate_hz = 0; c.validate(); }), "state_rate_hz");
  EXPECT_EQ(param_of([] { SessionConfig c; c.trials = {{{2000.0, 10.0}}}; c.validate(); }), "trials[0][0]");
  EXPECT_EQ(param_of([] { SessionConfig c; c.trials = {{{10.0, 10.0}, {20.0, 20.0}}}; c.validate(); }), "trials[0]");
  EXPECT_EQ(param_of([] { SessionConfig c; c.validate(); }), "(nothing thrown)");
}

TEST(TaskNames, RoundTrip_AndUnknownNamesAreRefused) {
  EXPECT_EQ(task_kind_from("multi"), TaskKind::multi);
  EXPECT_STREQ(to_string(task_kind_from("single")), "single");
  for (const char* m : {"proposed", "dav", "dv"}) EXPECT_STREQ(to_string(method_from(m)), m);
  EXPECT_EQ(param_of([] { method_from("fast"); }), "method");
  EXPECT_EQ(param_of([] { task_kind_from("double"); }), "task");
}

}  // namespace
