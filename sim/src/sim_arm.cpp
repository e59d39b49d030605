// The simulated UR5: Bullet btMultiBody world + Cartesian velocity controller (speedl
// semantics). Here: the configuration, the physics step with its joint limits, the snapshots and
// the RobotArm interface; the world and the controller have files of their own.
#include <algorithm>
#include <cmath>
#include <memory>

#include "bullet_convert.hpp"
#include "reach/core/errors.hpp"
#include "reach/sim/sim_arm.hpp"
#include "sim_arm_impl.hpp"

namespace reach::sim {
namespace {

double tilt_of(const Eigen::Matrix3d& r) { return std::acos(std::clamp(-r(2, 2), -1.0, 1.0)); }

}  // namespace

using arm_detail::eig;

void SimArmConfig::validate() const {
  require_within("physics_rate_hz", physics_rate_hz, 100.0, 10000.0);
  require_within("control_divider", control_divider, 1, 100);
  require_within("solver_iterations", solver_iterations, 1, 1000);
  require_within("gravity_mps2", gravity_mps2, 0.0, 20.0);
  board.validate();
  require_within("board_margin_m", board_margin_m, 0.0, 0.1);
  require_within("pen_length_m", pen_length_m, 0.0, 0.5);
  require_within("pen_height_m", pen_height_m, 0.0, 0.5);
  require(max_tool_speed_mps > 0.0 && max_tool_speed_mps <= kMaxToolSpeedLimit_mps, "max_tool_speed_mps",
          detail::to_text(max_tool_speed_mps), "(0, " + detail::to_text(kMaxToolSpeedLimit_mps) + "]");
  require_within("watchdog_s", watchdog_s, 0.0, kMaxDuration_s);
  require_within("watchdog_stop_accel_mps2", watchdog_stop_accel_mps2, kMinToolAccel_mps2, kMaxToolAccel_mps2);
  require_within("position_gain_per_s", position_gain_per_s, 0.0, 100.0);
  require_within("orientation_gain_per_s", orientation_gain_per_s, 0.0, 100.0);
  require_within("dls_epsilon", dls_epsilon, 0.0, 1.0);
  require_within("dls_lambda_max", dls_lambda_max, 0.0, 1.0);
  require(max_joint_speed_radps > 0.0 && max_joint_speed_radps <= kMaxJointSpeed_radps, "max_joint_speed_radps",
          detail::to_text(max_joint_speed_radps), "(0, pi]");
  if (start_xy_m) {
    const Eigen::Vector2d s = *start_xy_m;
    require(s.x() >= board.x_min_m - board_margin_m && s.x() <= board.x_max_m + board_margin_m &&
                s.y() >= board.y_min_m - board_margin_m && s.y() <= board.y_max_m + board_margin_m,
            "start_xy_m", detail::to_text(s.x()) + "," + detail::to_text(s.y()), "a point on the board");
  }
}

Vector6d SimArm::Impl::joint_positions() const {
  Vector6d q;
  for (int i = 0; i < kNumJoints; ++i) q[i] = body->getJointPos(i);
  return q;
}
Vector6d SimArm::Impl::joint_velocities() const {
  Vector6d qd;
  for (int i = 0; i < kNumJoints; ++i) qd[i] = body->getJointVel(i);
  return qd;
}

// Joint limits are in the world only while a joint is near one of its bounds (see Impl::limits).
void SimArm::Impl::update_limits(const Vector6d& q) {
  const ArmModel& m = kin.model();
  for (std::size_t i = 0; i < kNumJoints; ++i) {
    const double qi = q[static_cast<Eigen::Index>(i)];
    const double margin = std::min(qi - m.joints[i].lower_rad, m.joints[i].upper_rad - qi);
    if (!limit_active[i] && margin < arm_detail::kLimitEngage_rad) {
      world->addMultiBodyConstraint(limits[i].get());
      limit_active[i] = true;
    } else if (limit_active[i] && margin > arm_detail::kLimitRelease_rad) {
      world->removeMultiBodyConstraint(limits[i].get());
      limit_active[i] = false;
    }
  }
}

void SimArm::Impl::physics_step() {
  const Vector6d q = joint_positions();
  update_limits(q);
  kin.frames(q, frames);
  response.q_rad = q;
  response.m_inv = arm_detail::spd_inverse(kin.mass_matrix(frames));
  if (tick % static_cast<std::uint64_t>(cfg.control_divider) == 0) {
    control(h * cfg.control_divider);
    // Gravity feed-forward, refreshed with the controller (the arm moves < 1 mrad per control
    // period) and re-applied every step: Bullet clears joint torques after each step.
    if (cfg.gravity_feed_forward)
      tau_ff = kin.holding_torques(frames, Eigen::Vector3d(0.0, 0.0, -cfg.gravity_mps2));
  }
  if (cfg.gravity_feed_forward)
    for (int i = 0; i < kNumJoints; ++i) body->addJointTorque(i, tau_ff[i]);
  world->stepSimulation(h, 0);
  ++tick;
}

ArmState SimArm::Impl::snapshot() const {
  ArmState s;
  s.t_s = static_cast<double>(tick) * h;
  s.q_rad = joint_positions();
  s.qd_radps = joint_velocities();
  ChainFrames f;
  kin.frames(s.q_rad, f);
  const Eigen::Vector3d p = f.tip * tcp_in_tip;
  s.tcp_pose = f.tip * Eigen::Translation3d(tcp_in_tip);
  s.tcp_velocity_mps = (Kinematics::jacobian(f, p) * s.qd_radps).head<3>();
  s.reference_velocity_mps = v_ref;
  s.tilt_rad = tilt_of(f.tip.linear());
  if (!sigma_known) {
    sigma_min = smallest_singular_value(sigma_jacobian);
    sigma_known = true;
  }
  s.sigma_min = sigma_min;
  s.boundary_clamps = clamps;
  s.flags = flags;
  const ArmModel& m = kin.model();
  for (std::size_t i = 0; i < kNumJoints; ++i) {
    const double qi = s.q_rad[static_cast<Eigen::Index>(i)];
    if (qi < m.joints[i].lower_rad + arm_detail::kAtLimit_rad || qi > m.joints[i].upper_rad - arm_detail::kAtLimit_rad)
      s.flags.at_joint_limit = true;
  }
  return s;
}

SimArm::SimArm(SimArmConfig config) {
  config.validate();
  impl_ = std::make_unique<Impl>(std::move(config));
}
SimArm::~SimArm() = default;

void SimArm::speedl(const Eigen::Vector3d& v_base_mps, double accel_mps2, double duration_s) {
  check_speedl_arguments(v_base_mps, accel_mps2, duration_s);
  Impl& m = *impl_;
  Eigen::Vector3d v = v_base_mps;
  v.z() = 0.0;
  const double n = v.norm();
  m.flags.speed_capped = n > m.cfg.max_tool_speed_mps;
  if (m.flags.speed_capped) v *= m.cfg.max_tool_speed_mps / n;
  m.v_target = v;
  m.accel = accel_mps2;
  m.command_tick = m.tick;
  m.has_deadline = duration_s > 0.0;
  m.expire_tick = m.tick + static_cast<std::uint64_t>(std::llround(duration_s / m.h));
  m.flags.watchdog_tripped = false;
  m.flags.moving = m.v_target.squaredNorm() > 0.0 || m.v_ref.squaredNorm() > 0.0;
}

void SimArm::stopl(double accel_mps2) {
  require_within("accel_mps2", accel_mps2, kMinToolAccel_mps2, kMaxToolAccel_mps2);
  Impl& m = *impl_;
  m.v_target.setZero();
  m.accel = accel_mps2;
  m.has_deadline = false;
  m.command_tick = m.tick;
}

void SimArm::step(double dt_s) {
  require_within("dt_s", dt_s, 0.0, kMaxDuration_s);
  Impl& m = *impl_;
  m.t_target_s += dt_s;
  const double tol = 1e-6 * m.h;
  while (static_cast<double>(m.tick + 1) * m.h <= m.t_target_s + tol) {
    m.physics_step();
    if (m.sink && static_cast<double>(m.tick) * m.h + tol >= m.next_snapshot_s) {
      m.sink(m.snapshot());
      m.next_snapshot_s += m.snapshot_period_s;
    }
  }
}

double SimArm::time_s() const { return static_cast<double>(impl_->tick) * impl_->h; }
ArmState SimArm::state() const { return impl_->snapshot(); }

void SimArm::set_snapshot_sink(SnapshotSink sink, double rate_hz) {
  require_within("rate_hz", rate_hz, 1e-3, impl_->cfg.physics_rate_hz);
  impl_->sink = std::move(sink);
  impl_->snapshot_period_s = 1.0 / rate_hz;
  impl_->next_snapshot_s = time_s() + impl_->snapshot_period_s;
}

const SimArmConfig& SimArm::config() const { return impl_->cfg; }
const Kinematics& SimArm::kinematics() const { return impl_->kin; }
double SimArm::physics_step_s() const { return impl_->h; }
Eigen::Vector4d SimArm::allowed_xy_m() const { return impl_->allowed; }

std::array<Eigen::Vector3d, kNumJoints> SimArm::bullet_link_com_m() const {
  std::array<Eigen::Vector3d, kNumJoints> out;
  for (int i = 0; i < kNumJoints; ++i)
    out[static_cast<std::size_t>(i)] = eig(impl_->body->localPosToWorld(i, btVector3(0, 0, 0)));
  return out;
}

Vector6d SimArm::bullet_motor_torques_nm() const {
  Vector6d tau;
  for (int i = 0; i < kNumJoints; ++i)
    tau[i] = impl_->motors[static_cast<std::size_t>(i)]->getAppliedImpulse(0) / impl_->h;
  return tau;
}

Eigen::Isometry3d SimArm::bullet_flange_pose() const {
  const Impl& m = *impl_;
  const int last = kNumJoints - 1;
  // Flange = last link's body frame composed with (body frame in link frame)^-1 and the tip offset.
  const Eigen::Isometry3d tip_in_body =
      m.link_frames[static_cast<std::size_t>(last)].com_in_link.inverse() * m.kin.model().tip_in_last_link;
  const btTransform w = m.body->getLink(last).m_cachedWorldTransform;
  Eigen::Isometry3d body_w = Eigen::Isometry3d::Identity();
  const btMatrix3x3& b = w.getBasis();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) body_w.linear()(r, c) = b[r][c];
  body_w.translation() = eig(w.getOrigin());
  return body_w * tip_in_body;
}

}  // namespace reach::sim
