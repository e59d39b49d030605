#pragma once
// The simulated arm's state: the Bullet world built from the URDF model (sim_world.cpp), the
// Cartesian controller (sim_control.cpp) and the stepping and limits (sim_arm.cpp). Private to
// reach_sim.
#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Dense>
#include <btBulletDynamicsCommon.h>
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointLimitConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointMotor.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>

#include "joint_motor.hpp"
#include "reach/sim/sim_arm.hpp"

namespace reach::sim {
namespace arm_detail {

// The Bullet body frame of a link: at its COM, along the principal axes of its inertia.
struct PrincipalFrame {
  Eigen::Isometry3d com_in_link = Eigen::Isometry3d::Identity();
  Eigen::Vector3d inertia_diag = Eigen::Vector3d::Zero();
};
PrincipalFrame principal_frame(const LinkSpec& l);

// A joint's limit constraint joins the solver within kLimitEngage_rad of a bound (at 500 Hz and
// pi rad/s a joint moves 6 mrad per step) and leaves it beyond kLimitRelease_rad.
inline constexpr double kLimitEngage_rad = 0.2;
inline constexpr double kLimitRelease_rad = 0.3;
inline constexpr double kAtLimit_rad = 0.01;

}  // namespace arm_detail

struct SimArm::Impl {
  using PrincipalFrame = arm_detail::PrincipalFrame;
  using JointResponse = arm_detail::JointResponse;

  SimArmConfig cfg;
  Kinematics kin;
  double h = 0.0;  // physics step
  Eigen::Vector3d tcp_in_tip = Eigen::Vector3d::Zero();
  Eigen::Vector4d allowed;  // x_min, x_max, y_min, y_max

  // Bullet world; destroyed in reverse order by ~Impl.
  std::unique_ptr<btDefaultCollisionConfiguration> collision_config;
  std::unique_ptr<btCollisionDispatcher> dispatcher;
  std::unique_ptr<btDbvtBroadphase> broadphase;
  std::unique_ptr<btMultiBodyConstraintSolver> solver;
  std::unique_ptr<btMultiBodyDynamicsWorld> world;
  std::unique_ptr<btMultiBody> body;
  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  std::vector<std::unique_ptr<btMultiBodyLinkCollider>> colliders;
  std::vector<std::unique_ptr<btMultiBodyConstraint>> constraints;  // the motors
  // Joint limits are in the world only while a joint is near one of its bounds: far from them
  // the unilateral rows carry no impulse, and leaving them out halves the solver's rows.
  std::array<std::unique_ptr<btMultiBodyJointLimitConstraint>, kNumJoints> limits;
  std::array<bool, kNumJoints> limit_active{};
  std::array<btMultiBodyJointMotor*, kNumJoints> motors{};
  std::unique_ptr<btCollisionObject> board_object;
  std::array<PrincipalFrame, kNumJoints> link_frames;
  JointResponse response;  // M(q)^-1 for the motors' rows, refreshed every physics step
  btAlignedObjectArray<btQuaternion> scratch_q;
  btAlignedObjectArray<btVector3> scratch_m;

  // Controller state.
  std::uint64_t tick = 0;
  double t_target_s = 0.0;
  Eigen::Vector3d v_target = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_ref = Eigen::Vector3d::Zero();
  Eigen::Vector3d x_ref = Eigen::Vector3d::Zero();
  Eigen::Matrix3d r_des = Eigen::Matrix3d::Identity();
  double accel = kDefaultToolAccel_mps2;
  std::uint64_t command_tick = 0;
  std::uint64_t expire_tick = 0;
  bool has_deadline = false;
  std::uint64_t watchdog_ticks = 0;
  std::uint64_t clamps = 0;
  ArmFlags flags;
  // sigma_min of the last control step's Jacobian; computed on demand when it was above epsilon.
  mutable double sigma_min = 0.0;
  mutable bool sigma_known = true;
  Matrix6d sigma_jacobian = Matrix6d::Zero();
  Vector6d qd_cmd = Vector6d::Zero();
  Vector6d tau_ff = Vector6d::Zero();
  ChainFrames frames;

  SnapshotSink sink;
  double snapshot_period_s = 1.0 / kDefaultSnapshotRate_hz;
  double next_snapshot_s = 0.0;

  // sim_world.cpp: the world, the arm in it and its start pose.
  explicit Impl(SimArmConfig c);
  ~Impl();
  void build_world();
  void make_world();
  void add_arm_body();
  void add_motors_and_limits();
  void add_board();
  void add_collider(int link, const LinkSpec& spec, const Eigen::Isometry3d& com_in_link, bool with_pen);
  void place_at_start();

  // sim_control.cpp: the speedl reference and the Cartesian velocity controller.
  void update_reference(double dt);
  bool clamp_reference();  // holds x_ref in the allowed rectangle; true when it did
  void control(double dt);
  void limit_joint_speeds();

  // sim_arm.cpp: stepping, joint limits and snapshots.
  Vector6d joint_positions() const;
  Vector6d joint_velocities() const;
  void update_limits(const Vector6d& q);
  void physics_step();
  ArmState snapshot() const;
};

}  // namespace reach::sim
