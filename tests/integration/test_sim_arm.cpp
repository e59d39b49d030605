// The simulated UR5 in Bullet driven like a UR: speedl / stopl, board clamp, watchdog, speed cap,
// snapshots, and the tracking error of a replayed cursor trial.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <random>

#include <gtest/gtest.h>

#include "reach/core/errors.hpp"
#include "reach/sim/board.hpp"
#include "reach/sim/follow.hpp"
#include "reach/sim/sim_arm.hpp"

namespace rs = reach::sim;

namespace {
Eigen::Vector3d tcp(const rs::RobotArm& arm) { return arm.state().tcp_pose.translation(); }
}  // namespace

TEST(SimArm, BulletBodies_SitWhereTheUrdfKinematicsPutsThem) {
  rs::SimArm arm;
  const rs::ArmState s = arm.state();
  rs::ChainFrames f;
  arm.kinematics().frames(s.q_rad, f);
  const auto com = arm.bullet_link_com_m();
  for (std::size_t i = 0; i < 6; ++i)
    EXPECT_LT((com[i] - f.link[i] * arm.kinematics().model().links[i].com_m).norm(), 1e-12) << "link " << i;
  const Eigen::Isometry3d flange = arm.bullet_flange_pose();
  EXPECT_LT((flange.translation() - f.tip.translation()).norm(), 1e-12);
  EXPECT_LT((flange.linear() - f.tip.linear()).cwiseAbs().maxCoeff(), 1e-12);
  // And the same after the arm has moved under physics.
  arm.speedl({0.02, 0.03, 0.0}, 0.25, 0.0);
  arm.step(1.0);
  const rs::ArmState s2 = arm.state();
  arm.kinematics().frames(s2.q_rad, f);
  const auto com2 = arm.bullet_link_com_m();
  for (std::size_t i = 0; i < 6; ++i)
    EXPECT_LT((com2[i] - f.link[i] * arm.kinematics().model().links[i].com_m).norm(), 1e-9) << "link " << i;
}

TEST(SimArm, Start_IsAtTheBoardCentrePointingDown) {
  rs::SimArm arm;
  const rs::ArmState s = arm.state();
  EXPECT_LT((s.tcp_pose.translation() - Eigen::Vector3d(-0.475, 0.0, 0.0)).norm(), 1e-9);
  EXPECT_LT(s.tilt_rad, 1e-9);
  EXPECT_EQ(arm.physics_step_s(), 1.0 / 500.0);
}

TEST(SimArm, HoldingStillUnderGravity_DoesNotSag) {
  rs::SimArm arm;
  const Eigen::Vector3d p0 = tcp(arm);
  arm.step(3.0);
  EXPECT_NEAR(arm.time_s(), 3.0, 1e-12);
  EXPECT_LT((tcp(arm) - p0).norm(), 1e-4);
}

TEST(SimArm, GravityActsAndTheFeedForwardCarriesItNotTheMotors) {
  // Without feed-forward the velocity motors carry the gravity load (impulse = torque x step)...
  rs::SimArmConfig c;
  c.gravity_feed_forward = false;
  rs::SimArm bare(c);
  bare.step(0.2);
  rs::ChainFrames f;
  bare.kinematics().frames(bare.state().q_rad, f);
  const rs::Vector6d hold = bare.kinematics().holding_torques(f, Eigen::Vector3d(0, 0, -9.81));
  const rs::Vector6d motor = bare.bullet_motor_torques_nm();
  EXPECT_GT(std::abs(hold[1]), 10.0);  // the shoulder lifts a real load
  EXPECT_LT((motor - hold).cwiseAbs().maxCoeff(), 0.05 * hold.cwiseAbs().maxCoeff());
  // ...with it (the default) they are left with almost nothing to do.
  rs::SimArm arm;
  arm.step(0.2);
  EXPECT_LT(arm.bullet_motor_torques_nm().cwiseAbs().maxCoeff(), 0.05 * hold.cwiseAbs().maxCoeff());
}

namespace {
struct FollowFigures {
  double speed_error = 0, height_error_m = 0, tilt_rad = 0;
};
FollowFigures follow_figures(const Eigen::Vector2d& v) {
  rs::SimArm arm;
  const double z0 = tcp(arm).z();
  const std::vector<rs::TracePoint> tr = rs::follow_constant_velocity(arm, v, {});
  FollowFigures f;
  for (const rs::TracePoint& p : tr) {
    f.height_error_m = std::max(f.height_error_m, std::abs(p.z_m - z0));
    f.tilt_rad = std::max(f.tilt_rad, p.tilt_rad);
  }
  // Steady state: from 1 s (the 0.25 m/s^2 ramp takes 0.11 s) to 5 s.
  const rs::TracePoint& a = tr[50];
  const rs::TracePoint& b = tr.back();
  const Eigen::Vector2d speed((b.x_m - a.x_m) / (b.t_s - a.t_s), (b.y_m - a.y_m) / (b.t_s - a.t_s));
  f.speed_error = (speed - v).norm() / v.norm();
  return f;
}
}  // namespace

TEST(SimArm, Following27mmPerSecondAlongEachBoardAxis_MeetsSpeedHeightAndTiltLimits) {
  for (const Eigen::Vector2d& v : {Eigen::Vector2d(0.027, 0), Eigen::Vector2d(-0.027, 0), Eigen::Vector2d(0, 0.027),
                                   Eigen::Vector2d(0, -0.027)}) {
    const FollowFigures f = follow_figures(v);
    std::printf("follow (%+.3f, %+.3f) m/s: speed error %.4f %%, height error %.4f mm, tilt %.5f deg\n", v.x(), v.y(),
                100 * f.speed_error, 1000 * f.height_error_m, f.tilt_rad * 180 / std::numbers::pi);
    EXPECT_LT(f.speed_error, 0.01) << v.transpose();
    EXPECT_LT(f.height_error_m, 1e-3) << v.transpose();
    EXPECT_LT(f.tilt_rad, 0.5 * std::numbers::pi / 180) << v.transpose();
  }
}

TEST(SimArm, Speedl_AcceleratesAtTheGivenToolAcceleration) {
  rs::SimArm arm;
  arm.speedl({0.05, 0.0, 0.0}, 0.25, 0.0);
  arm.step(0.096);  // still ramping: 0.25 m/s^2 * 0.096 s = 0.024 m/s (12 ticks of the 125 Hz controller)
  EXPECT_NEAR(arm.state().reference_velocity_mps.x(), 0.024, 1e-9);
  EXPECT_NEAR(arm.state().tcp_velocity_mps.x(), 0.024, 2e-3);
  arm.step(0.3);
  EXPECT_NEAR(arm.state().reference_velocity_mps.x(), 0.05, 1e-12);
}

TEST(SimArm, SpeedlDuration_DeceleratesToRestWhenNoNewCommandArrives) {
  rs::SimArm arm;
  arm.speedl({0.0, 0.03, 0.0}, 0.25, 0.5);
  arm.step(0.5);
  EXPECT_NEAR(arm.state().reference_velocity_mps.y(), 0.03, 1e-12);
  arm.step(0.03 / 0.25 + 0.01);  // the deceleration takes 0.12 s
  EXPECT_EQ(arm.state().reference_velocity_mps.norm(), 0.0);
  arm.step(0.5);
  EXPECT_LT(arm.state().tcp_velocity_mps.norm(), 1e-4);
  EXPECT_FALSE(arm.state().flags.moving);
  EXPECT_FALSE(arm.state().flags.watchdog_tripped);
}

TEST(SimArm, Stopl_BringsTheToolToRestAtTheGivenDeceleration) {
  rs::SimArm arm;
  arm.speedl({0.04, 0.0, 0.0}, 0.25, 0.0);
  arm.step(0.5);
  arm.stopl(2.0);
  arm.step(0.019);
  EXPECT_GT(arm.state().reference_velocity_mps.x(), 0.0);
  arm.step(0.003);
  EXPECT_EQ(arm.state().reference_velocity_mps.norm(), 0.0);
}

TEST(SimArm, Watchdog_StopsTheArmWithinItsLimitWhenCommandsStop) {
  rs::SimArm arm;  // 1 s watchdog
  arm.speedl({0.03, 0.02, 0.0}, 0.25, 0.0);  // no duration: would run forever
  arm.step(0.999);
  EXPECT_TRUE(arm.state().flags.moving);
  EXPECT_FALSE(arm.state().flags.watchdog_tripped);
  arm.step(0.011);  // the limit passes; the stop deceleration (10 m/s^2) takes 4 ms
  EXPECT_TRUE(arm.state().flags.watchdog_tripped);
  EXPECT_EQ(arm.state().reference_velocity_mps.norm(), 0.0);
  arm.step(0.2);
  EXPECT_LT(arm.state().tcp_velocity_mps.norm(), 1e-3);
  const Eigen::Vector3d p = tcp(arm);
  arm.step(1.0);
  EXPECT_LT((tcp(arm) - p).norm(), 1e-4);
}

TEST(SimArm, RegularCommands_KeepTheWatchdogQuiet) {
  rs::SimArm arm;
  for (int k = 0; k < 6; ++k) {
    arm.speedl({0.02, 0.0, 0.0}, 0.25, 0.0);
    arm.step(0.5);
  }
  EXPECT_FALSE(arm.state().flags.watchdog_tripped);
  EXPECT_TRUE(arm.state().flags.moving);
}

TEST(SimArm, CommandIntoTheBoardEdge_StopsTheTcpAtTheEdgeAndReportsIt) {
  rs::SimArm arm;
  EXPECT_EQ(arm.state().boundary_clamps, 0u);
  arm.speedl({0.0, 0.2, 0.0}, 1.0, 0.0);  // toward y_max = 0.4015 m: reached after ~2.1 s
  for (int k = 0; k < 8; ++k) {
    arm.step(0.5);
    arm.speedl({0.0, 0.2, 0.0}, 1.0, 0.0);
  }
  const rs::ArmState s = arm.state();
  EXPECT_TRUE(s.flags.at_boundary);
  EXPECT_EQ(s.boundary_clamps, 1u);
  EXPECT_NEAR(s.tcp_pose.translation().y(), 0.4015, 5e-4);
  EXPECT_LE(s.tcp_pose.translation().y(), 0.4015 + 5e-4);
  EXPECT_LT(s.tcp_velocity_mps.norm(), 1e-3);
  // Moving back off the edge clears the flag.
  arm.speedl({0.0, -0.02, 0.0}, 1.0, 0.0);
  arm.step(0.2);
  EXPECT_FALSE(arm.state().flags.at_boundary);
}

TEST(SimArm, EveryBoardCorner_IsReachedAndHeldByDrivingIntoIt) {
  const rs::Board b;
  for (const Eigen::Vector2d& corner : {Eigen::Vector2d(b.x_min_m, b.y_min_m), Eigen::Vector2d(b.x_min_m, b.y_max_m),
                                        Eigen::Vector2d(b.x_max_m, b.y_min_m), Eigen::Vector2d(b.x_max_m, b.y_max_m)}) {
    rs::SimArm arm;
    const Eigen::Vector2d d = (corner - b.centre_m()).normalized();
    for (int k = 0; k < 6; ++k) {
      arm.speedl({0.25 * d.x(), 0.25 * d.y(), 0.0}, 1.0, 0.0);
      arm.step(0.5);
    }
    arm.stopl();
    arm.step(0.5);
    const rs::ArmState s = arm.state();
    EXPECT_LT((s.tcp_pose.translation().head<2>() - corner).norm(), 1e-3) << corner.transpose();
    EXPECT_LT(std::abs(s.tcp_pose.translation().z()), 1e-3) << corner.transpose();
    EXPECT_LT(s.tilt_rad, 0.5 * std::numbers::pi / 180) << corner.transpose();
    EXPECT_FALSE(s.flags.near_singularity);
    EXPECT_GT(s.sigma_min, 0.05);
  }
}

TEST(SimArm, JointLimitConstraint_StopsAJointAtItsUrdfLimit) {
  // The elbow folds as the pen comes toward the robot; give it a limit 0.1 rad past the start.
  const double q3_start = rs::SimArm().state().q_rad[2];
  std::ifstream in(rs::default_urdf_path());
  std::stringstream ss;
  ss << in.rdbuf();
  std::string urdf = ss.str();
  const std::string elbow = R"(<limit lower="-3.141592653589793" upper="3.141592653589793" effort="150.0")";
  ASSERT_NE(urdf.find(elbow), std::string::npos);
  urdf.replace(urdf.find(elbow), elbow.size(),
               R"(<limit lower="-3.141592653589793" upper=")" + std::to_string(q3_start + 0.1) + R"(" effort="150.0")");
  const std::string path = testing::TempDir() + "ur5_narrow_elbow.urdf";
  std::ofstream(path) << urdf;
  rs::SimArmConfig c;
  c.urdf_path = path;
  rs::SimArm arm(c);
  double q3_max = 0;
  for (int k = 0; k < 200; ++k) {
    if (k % 25 == 0) arm.speedl({0.1, 0.0, 0.0}, 0.5, 0.0);
    arm.step(0.01);
    q3_max = std::max(q3_max, arm.state().q_rad[2]);
  }
  EXPECT_LT(q3_max, q3_start + 0.1 + 0.01);
  EXPECT_GT(q3_max, q3_start + 0.1 - 0.02);
  EXPECT_TRUE(arm.state().flags.at_joint_limit);
  EXPECT_LT(arm.state().tcp_pose.translation().x(), -0.30);  // it could not get near the edge (-0.24)
  std::remove(path.c_str());
}

TEST(SimArm, ApproachingTheShoulderSingularity_IsReportedAndJointSpeedsStayBounded) {
  // A board that reaches into the column above the base (flange radius d4 = 0.109 m is singular).
  rs::SimArmConfig c;
  c.board.x_min_m = -0.40;
  c.board.x_max_m = -0.05;
  c.board.y_min_m = -0.2;
  c.board.y_max_m = 0.2;
  c.start_xy_m = Eigen::Vector2d(-0.30, 0.0);
  rs::SimArm arm(c);
  EXPECT_FALSE(arm.state().flags.near_singularity);
  bool reported = false;
  double max_qd = 0, min_sigma = 1;
  for (int k = 0; k < 500; ++k) {  // 5 s toward the base: x from -0.30 past -0.109 m
    if (k % 25 == 0) arm.speedl({0.05, 0.0, 0.0}, 0.25, 0.0);
    arm.step(0.01);
    const rs::ArmState s = arm.state();
    reported = reported || s.flags.near_singularity;
    max_qd = std::max(max_qd, s.qd_radps.cwiseAbs().maxCoeff());
    min_sigma = std::min(min_sigma, s.sigma_min);
  }
  EXPECT_TRUE(reported);
  EXPECT_LT(min_sigma, 0.05);
  EXPECT_LE(max_qd, std::numbers::pi * 1.05);
}

TEST(SimArm, SpeedAboveTheCap_IsCappedAndReported) {
  rs::SimArm arm;
  arm.speedl({0.3, 0.4, 0.0}, 5.0, 0.0);  // 0.5 m/s, cap 0.25 m/s
  EXPECT_TRUE(arm.state().flags.speed_capped);
  arm.step(0.2);
  EXPECT_NEAR(arm.state().reference_velocity_mps.norm(), 0.25, 1e-9);
  EXPECT_NEAR(arm.state().reference_velocity_mps.x() / arm.state().reference_velocity_mps.y(), 0.75, 1e-9);
  arm.speedl({0.01, 0.0, 0.0});
  EXPECT_FALSE(arm.state().flags.speed_capped);
}

TEST(SimArm, JointSpeedLimit_ScalesTheWholeCommandKeepingItsDirection) {
  rs::SimArmConfig c;
  c.max_joint_speed_radps = 0.05;  // far below what 0.2 m/s needs near the robot
  c.start_xy_m = Eigen::Vector2d(-0.30, 0.0);
  rs::SimArm arm(c);
  const Eigen::Vector3d p0 = tcp(arm);
  arm.speedl({0.0, 0.2, 0.0}, 2.0, 0.0);
  arm.step(0.3);
  const rs::ArmState s = arm.state();
  EXPECT_TRUE(s.flags.joint_speed_scaled);
  EXPECT_LE(s.qd_radps.cwiseAbs().maxCoeff(), 0.05 * 1.05);
  const Eigen::Vector3d d = tcp(arm) - p0;
  EXPECT_GT(d.y(), 0.0);
  EXPECT_LT(std::abs(d.x()) / d.y(), 0.05);  // still moving along +y
  EXPECT_LT(std::abs(d.z()), 1e-3);
}

TEST(SimArm, Snapshots_ArePublishedAtTheConfiguredRate) {
  rs::SimArm arm;
  std::vector<double> times;
  arm.set_snapshot_sink([&](const rs::ArmState& s) { times.push_back(s.t_s); });
  arm.step(1.0);
  ASSERT_EQ(times.size(), 60u);
  EXPECT_NEAR(times.front(), 1.0 / 60, 0.002);
  EXPECT_NEAR(times.back(), 1.0, 0.002);
  times.clear();
  arm.set_snapshot_sink([&](const rs::ArmState& s) { times.push_back(s.t_s); }, 10.0);
  arm.step(1.0);
  EXPECT_EQ(times.size(), 10u);
}

TEST(SimArm, BadArguments_AreRejectedNamingTheParameter) {
  rs::SimArm arm;
  auto message = [](auto&& f) {
    try {
      f();
    } catch (const reach::InvalidArgument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message([&] { arm.speedl({0.01, 0, 0}, 0.0, 0.0); }).find("accel_mps2"), std::string::npos);
  EXPECT_NE(message([&] { arm.speedl({0.01, 0, 0}, 0.25, -1.0); }).find("duration_s"), std::string::npos);
  EXPECT_NE(message([&] { arm.speedl({0.01, 0, 0.01}); }).find("v_base_mps[2]"), std::string::npos);
  EXPECT_NE(message([&] { arm.speedl({NAN, 0, 0}); }).find("v_base_mps"), std::string::npos);
  EXPECT_NE(message([&] { arm.stopl(-1.0); }).find("accel_mps2"), std::string::npos);
  EXPECT_NE(message([&] { arm.step(-0.1); }).find("dt_s"), std::string::npos);
  rs::SimArmConfig c;
  c.physics_rate_hz = 10;
  EXPECT_NE(message([&] { rs::SimArm bad(c); }).find("physics_rate_hz"), std::string::npos);
  c = {};
  c.start_xy_m = Eigen::Vector2d(0.5, 0.0);
  EXPECT_NE(message([&] { rs::SimArm bad(c); }).find("start_xy_m"), std::string::npos);
}

// A single-target trial of the paper (method.md §7, §9): the cursor starts at the workspace
// centre, one decision every 0.5 s (4 directions, about 90 % correct), speeds 18-36 px/s by
// distance, attenuation (eq. 11) on a change of class; the arm follows the mapped velocity
// (eq. 12) with one speedl per step. Tracking error = |projected cursor - TCP| at each step.
TEST(SimArm, ReplayedSingleTargetTrial_TracksTheCursorWithinAFewMillimetres) {
  const rs::CursorToBoard map;
  std::mt19937 rng(2016);
  double sum_mm = 0, final_mm = 0;
  int n_steps = 0, n_trials = 0;
  for (int trial = 0; trial < 4; ++trial) {
    rs::SimArm arm;
    const double radius = 30;
    std::uniform_real_distribution<double> ux(radius, 1060 - radius), uy(radius, 620 - radius);
    const Eigen::Vector2d target(ux(rng), uy(rng));
    Eigen::Vector2d p(530, 310), v_prev = Eigen::Vector2d::Zero();
    int prev_class = -1, hits = 0;
    std::uniform_real_distribution<double> u01(0, 1);
    for (int k = 0; k < 80 && hits < 4; ++k) {  // 40 s at most
      const Eigen::Vector2d d = target - p;
      // The correct class: the larger component of the way to the target (screen axes, y down).
      int cls = std::abs(d.x()) > std::abs(d.y()) ? (d.x() > 0 ? 2 : 4) : (d.y() > 0 ? 3 : 1);
      if (u01(rng) > 0.9) cls = 1 + static_cast<int>(u01(rng) * 4) % 4;
      const double dist = d.norm();
      const double speed = dist > 150 ? 36 : dist > 60 ? 27 : 18;  // px/s
      const Eigen::Vector2d vd = cls == 1 ? Eigen::Vector2d(0, -speed)
                                 : cls == 2 ? Eigen::Vector2d(speed, 0)
                                 : cls == 3 ? Eigen::Vector2d(0, speed)
                                            : Eigen::Vector2d(-speed, 0);
      const Eigen::Vector2d v = (cls == prev_class || prev_class < 0) ? vd : Eigen::Vector2d(v_prev - v_prev / 4 + vd);
      prev_class = cls;
      v_prev = v;
      const Eigen::Vector2d p_next = (p + v * 0.5).cwiseMax(Eigen::Vector2d(0, 0)).cwiseMin(Eigen::Vector2d(1060, 620));
      const Eigen::Vector2d v_applied = (p_next - p) / 0.5;  // the clamp at the workspace edge
      p = p_next;
      const Eigen::Vector2d v_robot = map.velocity_mps(v_applied);
      arm.speedl({v_robot.x(), v_robot.y(), 0.0}, 0.25, 0.5);
      arm.step(0.5);
      const rs::TrackingError e = map.tracking_error(p, arm.state().tcp_pose.translation().head<2>());
      sum_mm += e.mm;
      final_mm = e.mm;
      ++n_steps;
      hits = (p - target).norm() < 30 ? hits + 1 : 0;
    }
    ++n_trials;
  }
  const double mean_mm = sum_mm / n_steps;
  const double diag_mm = 1000 * rs::Board{}.diagonal_m();
  std::printf("replayed %d single-target trials, %d steps: mean tracking error %.3f mm (%.5f of the %.1f mm "
              "diagonal), last %.3f mm\n",
              n_trials, n_steps, mean_mm, mean_mm / diag_mm, diag_mm, final_mm);
  RecordProperty("tracking_error_mean_mm", std::to_string(mean_mm));
  EXPECT_LT(mean_mm, 5.0);
  EXPECT_GT(mean_mm, 0.0);
}
