// The speed function (eq. 9, 13), the direction map (eq. 10), the attenuation law (eq. 11),
// the three control methods, the cursor step and the robot mapping (eq. 12).
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "reach/core/errors.hpp"
#include "reach/core/velocity.hpp"

namespace {

using namespace reach::core;

std::vector<double> grid_sigmas() {
  std::vector<double> s;
  for (int i = -5; i <= 5; ++i) s.push_back(i / 10.0);
  return s;
}

TEST(SpeedFunction, HitsEndpointsAndMidpointForEverySigmaOfTheGrid) {
  for (const double sigma : grid_sigmas()) {
    const SpeedFunction v(sigma);
    EXPECT_NEAR(v(-1.0), 18.0, 1e-12) << "sigma " << sigma;
    EXPECT_DOUBLE_EQ(v(sigma), 27.0) << "sigma " << sigma;
    EXPECT_NEAR(v(1.0), 36.0, 1e-12) << "sigma " << sigma;
  }
}

TEST(SpeedFunction, IsMonotoneAndStaysInRange) {
  for (const double sigma : grid_sigmas()) {
    const SpeedFunction v(sigma);
    double prev = v(-1.0);
    for (int i = 1; i <= 2000; ++i) {
      const double d = -1.0 + i / 1000.0;
      const double cur = v(std::min(d, 1.0));
      EXPECT_GE(cur, prev) << "sigma " << sigma << " d " << d;
      EXPECT_GE(cur, 18.0 - 1e-12);
      EXPECT_LE(cur, 36.0 + 1e-12);
      prev = cur;
    }
  }
}

TEST(SpeedFunction, IsFlatAtSigma) {
  for (const double sigma : grid_sigmas()) {
    const SpeedFunction v(sigma);
    for (const double h : {1e-3, 1e-2}) {
      // Cubic: within h of σ the change is at most 9·(h/0.5)³ = 72·h³, no linear term.
      EXPECT_LT(std::abs(v(sigma + h) - 27.0), 100.0 * h * h * h) << "sigma " << sigma;
      EXPECT_LT(std::abs(v(sigma - h) - 27.0), 100.0 * h * h * h) << "sigma " << sigma;
    }
    EXPECT_GT(v(sigma + 1e-3), 27.0);
    EXPECT_LT(v(sigma - 1e-3), 27.0);
  }
}

TEST(SpeedFunction, HandWorkedValues) {
  const SpeedFunction v(0.0);
  EXPECT_DOUBLE_EQ(v(0.5), 27.0 + 9.0 * 0.125);
  EXPECT_DOUBLE_EQ(v(-0.5), 27.0 - 9.0 * 0.125);
  const SpeedFunction w(0.2);
  EXPECT_NEAR(w(0.6), 27.0 + 9.0 * std::pow(0.4 / 0.8, 3), 1e-12);
  EXPECT_NEAR(w(-0.4), 27.0 - 9.0 * std::pow(0.6 / 1.2, 3), 1e-12);
}

TEST(SpeedFunction, RejectsBadParameters) {
  EXPECT_THROW(SpeedFunction(1.0), reach::InvalidArgument);
  EXPECT_THROW(SpeedFunction(-1.0), reach::InvalidArgument);
  EXPECT_THROW(SpeedFunction(0.0, 36.0, 18.0), reach::InvalidArgument);
  EXPECT_THROW(SpeedFunction(0.0)(1.5), reach::InvalidArgument);
  EXPECT_THROW(SpeedFunction(0.0)(std::nan("")), reach::InvalidArgument);
}

TEST(ConstantSpeed, IsTheHighCubicAtTheMeanD) {
  const SpeedFunction v(0.1);
  EXPECT_NEAR(constant_speed(v, 0.55), 27.0 + 9.0 * std::pow(0.45 / 0.9, 3), 1e-12);
  EXPECT_DOUBLE_EQ(constant_speed(v, 1.0), 36.0);
  EXPECT_DOUBLE_EQ(constant_speed(v, 0.1), 27.0);
}

TEST(DirectionMap, ScreenAxesWithYDown) {
  EXPECT_EQ(direction_velocity(0, 20.0), Eigen::Vector2d(0, -20));  // up
  EXPECT_EQ(direction_velocity(1, 20.0), Eigen::Vector2d(20, 0));   // right
  EXPECT_EQ(direction_velocity(2, 20.0), Eigen::Vector2d(0, 20));   // down
  EXPECT_EQ(direction_velocity(3, 20.0), Eigen::Vector2d(-20, 0));  // left
  EXPECT_THROW(direction_velocity(4, 20.0), reach::InvalidArgument);
  EXPECT_THROW(direction_velocity(-1, 20.0), reach::InvalidArgument);
}

TEST(ProposedLaw, HandWorkedSequenceOfChangeAndRepeat) {
  ProposedLaw law{SpeedFunction(0.0)};
  // Step 1 (first step, counts as a change from rest): right at d = 1 → 36 px/s.
  EXPECT_EQ(law.step(1, 1.0), Eigen::Vector2d(36, 0));
  // Step 2, change to down at d = 0 → v_d = (0, 27); v̂ = (36, 0)·3/4 + (0, 27) = (27, 27).
  EXPECT_EQ(law.step(2, 0.0), Eigen::Vector2d(27, 27));
  // Step 3, repeated down at d = −1 → v̂ = v_d = (0, 18): the history is dropped.
  EXPECT_EQ(law.step(2, -1.0), Eigen::Vector2d(0, 18));
  EXPECT_DOUBLE_EQ(law.last_speed(), 18.0);
  // Step 4, change to up at d = 0.5 → v_d = (0, −28.125); v̂ = (0, 13.5) + v_d.
  EXPECT_EQ(law.step(0, 0.5), Eigen::Vector2d(0, 13.5 - 28.125));
  law.reset();
  EXPECT_EQ(law.velocity(), Eigen::Vector2d::Zero());
  EXPECT_EQ(law.previous_class(), -1);
}

TEST(DavLaw, AttenuatesWithConstantSpeedIgnoringD) {
  DavLaw law(30.0);
  EXPECT_EQ(law.step(3, -1.0), Eigen::Vector2d(-30, 0));
  EXPECT_EQ(law.step(0, 1.0), Eigen::Vector2d(-22.5, -30));  // (−30,0)·3/4 + (0,−30)
  EXPECT_EQ(law.step(1, 0.3), Eigen::Vector2d(30 - 16.875, -22.5));
  EXPECT_EQ(law.step(1, 0.3), Eigen::Vector2d(30, 0));
}

TEST(DvLaw, NeverAttenuates) {
  DvLaw law(30.0);
  const std::vector<int> classes{0, 1, 1, 3, 2, 0, 0, 1};
  for (const int c : classes) EXPECT_EQ(law.step(c, 0.9), direction_velocity(c, 30.0)) << "class " << c;
}

TEST(VelocityLaw, OneInterfaceThreeImplementations) {
  const SpeedFunction s(0.0);
  const auto p = make_velocity_law(ControlMethod::proposed, s, 30.0);
  const auto a = make_velocity_law(ControlMethod::dav, s, 30.0);
  const auto v = make_velocity_law(ControlMethod::dv, s, 30.0);
  EXPECT_EQ(p->name(), "proposed");
  EXPECT_EQ(a->name(), "dav");
  EXPECT_EQ(v->name(), "dv");
  EXPECT_EQ(p->step(1, 1.0), Eigen::Vector2d(36, 0));
  EXPECT_EQ(a->step(1, 1.0), Eigen::Vector2d(30, 0));
  EXPECT_EQ(v->step(1, 1.0), Eigen::Vector2d(30, 0));
}

TEST(CursorStep, MovesByVelocityTimesStepAndClampsToTheWorkspace) {
  EXPECT_EQ(cursor_step({530, 310}, {36, -18}, 0.5), Eigen::Vector2d(548, 301));
  EXPECT_EQ(cursor_step({1050, 5}, {36, -18}, 0.5), Eigen::Vector2d(1060, 0));
  EXPECT_EQ(cursor_step({2, 615}, {-36, 18}, 0.5), Eigen::Vector2d(0, 620));
  EXPECT_THROW(cursor_step({0, 0}, {1, 1}, -0.5), reach::InvalidArgument);
}

TEST(RobotMapping, VelocityFollowsEquation12) {
  const Eigen::Vector2d va = robot_velocity({10.6, 6.2});
  EXPECT_NEAR(va.x(), -470.0 * 6.2 / 620.0, 1e-12);  // robot x from screen y, negated
  EXPECT_NEAR(va.y(), -803.0 * 10.6 / 1060.0, 1e-12);  // robot y from screen x, negated
}

TEST(RobotMapping, CursorCornersLandOnRobotCorners) {
  RobotMapping m;
  m.robot_centre_mm = {400.0, 0.0};
  const double hx = 470.0 / 2, hy = 803.0 / 2;
  EXPECT_TRUE(robot_position({0, 0}, m).isApprox(Eigen::Vector2d(400 + hx, hy)));
  EXPECT_TRUE(robot_position({1060, 0}, m).isApprox(Eigen::Vector2d(400 + hx, -hy)));
  EXPECT_TRUE(robot_position({0, 620}, m).isApprox(Eigen::Vector2d(400 - hx, hy)));
  EXPECT_TRUE(robot_position({1060, 620}, m).isApprox(Eigen::Vector2d(400 - hx, -hy)));
  EXPECT_TRUE(robot_position({530, 310}, m).isApprox(Eigen::Vector2d(400, 0)));
  // The robot span is the whole 470 × 803 mm board.
  EXPECT_NEAR((robot_position({0, 0}, m) - robot_position({1060, 620}, m)).cwiseAbs().x(), 470.0, 1e-9);
  EXPECT_NEAR((robot_position({0, 0}, m) - robot_position({1060, 620}, m)).cwiseAbs().y(), 803.0, 1e-9);
}

}  // namespace
