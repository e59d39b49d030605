#pragma once
// The simulated UR5: a Bullet btMultiBody world (fixed explicit sub-steps, gravity on) driven by
// a Cartesian velocity controller with speedl semantics, board clamp, speed cap and watchdog.
#include <array>
#include <memory>
#include <optional>
#include <string>

#include "reach/sim/board.hpp"
#include "reach/sim/model.hpp"
#include "reach/sim/robot_arm.hpp"

namespace reach::sim {

struct SimArmConfig {
  std::string urdf_path;                      // empty: default_urdf_path()
  double physics_rate_hz = kDefaultPhysicsRate_hz;
  int control_divider = 4;                    // controller every n-th physics step: 125 Hz, the CB3 loop
  int solver_iterations = 10;
  double gravity_mps2 = 9.81;
  bool gravity_feed_forward = true;           // joint torques that hold the links against gravity
  Board board;
  double board_margin_m = 0.0;                // the TCP may leave the board by this much
  double pen_length_m = kDefaultPenLength_m;  // TCP along tool z from the flange
  double pen_height_m = 0.0;                  // TCP height above the board surface
  std::optional<Eigen::Vector2d> start_xy_m;  // empty: the board centre
  double max_tool_speed_mps = kDefaultMaxToolSpeed_mps;
  double watchdog_s = kDefaultWatchdog_s;     // 0 disables it
  double watchdog_stop_accel_mps2 = kDefaultStopAccel_mps2;
  double position_gain_per_s = 5.0;           // Cartesian feedback on the integrated target
  double orientation_gain_per_s = 5.0;
  double dls_epsilon = kDefaultDlsEpsilon;
  double dls_lambda_max = kDefaultDlsLambdaMax;
  double max_joint_speed_radps = kMaxJointSpeed_radps;

  void validate() const;  // throws reach::InvalidArgument naming the field
};

// Not thread-safe: one owner (the session loop) calls it; snapshots are copies.
class SimArm final : public RobotArm {
public:
  explicit SimArm(SimArmConfig config = {});
  ~SimArm() override;
  SimArm(const SimArm&) = delete;
  SimArm& operator=(const SimArm&) = delete;

  void speedl(const Eigen::Vector3d& v_base_mps, double accel_mps2 = kDefaultToolAccel_mps2,
              double duration_s = 0.0) override;
  void stopl(double accel_mps2 = kDefaultStopAccel_mps2) override;
  void step(double dt_s) override;
  double time_s() const override;
  ArmState state() const override;
  void set_snapshot_sink(SnapshotSink sink, double rate_hz = kDefaultSnapshotRate_hz) override;

  const SimArmConfig& config() const;
  const Kinematics& kinematics() const;
  double physics_step_s() const;
  // The rectangle the TCP is held in (board plus margin), base frame.
  Eigen::Vector4d allowed_xy_m() const;  // x_min, x_max, y_min, y_max
  // As Bullet sees them: link COM positions and the flange pose (for checking the model).
  std::array<Eigen::Vector3d, kNumJoints> bullet_link_com_m() const;
  Eigen::Isometry3d bullet_flange_pose() const;
  // Torque each joint motor applied in the last physics step (its impulse / step).
  Vector6d bullet_motor_torques_nm() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace reach::sim
