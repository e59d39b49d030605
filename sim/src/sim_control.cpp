// The simulated arm's controller: the speedl reference (acceleration-limited, held on the board,
// stopped by its deadline or the watchdog) and the Cartesian velocity law through the DLS inverse.
#include <algorithm>
#include <cmath>

#include "sim_arm_impl.hpp"

namespace reach::sim {
namespace {

Eigen::Vector3d rotation_error(const Eigen::Matrix3d& target, const Eigen::Matrix3d& current) {
  const Eigen::AngleAxisd aa(target * current.transpose());
  return aa.axis() * aa.angle();
}

}  // namespace

void SimArm::Impl::update_reference(double dt) {
  const bool active = v_target.squaredNorm() > 0.0 || v_ref.squaredNorm() > 0.0;
  if (has_deadline && tick >= expire_tick) {
    v_target.setZero();
    has_deadline = false;
  }
  if (active && watchdog_ticks > 0 && tick - command_tick >= watchdog_ticks && !flags.watchdog_tripped) {
    v_target.setZero();
    has_deadline = false;
    accel = cfg.watchdog_stop_accel_mps2;
    flags.watchdog_tripped = true;
  }
  Eigen::Vector3d dv = v_target - v_ref;
  const double lim = accel * dt;
  if (dv.norm() > lim) dv *= lim / dv.norm();
  v_ref += dv;
  x_ref.head<2>() += v_ref.head<2>() * dt;
  const bool clamped = clamp_reference();
  if (clamped && !flags.at_boundary) ++clamps;
  flags.at_boundary = clamped;
  flags.moving = v_target.squaredNorm() > 0.0 || v_ref.squaredNorm() > 0.0;
}

bool SimArm::Impl::clamp_reference() {
  bool clamped = false;
  for (int a = 0; a < 2; ++a) {
    const double lo = allowed[2 * a], hi = allowed[2 * a + 1];
    if (x_ref[a] < lo) {
      x_ref[a] = lo;
      v_ref[a] = std::max(0.0, v_ref[a]);
      clamped = true;
    } else if (x_ref[a] > hi) {
      x_ref[a] = hi;
      v_ref[a] = std::min(0.0, v_ref[a]);
      clamped = true;
    }
  }
  return clamped;
}

void SimArm::Impl::control(double dt) {
  update_reference(dt);
  const Eigen::Vector3d p = frames.tip * tcp_in_tip;
  Vector6d twist;
  twist.head<3>() = v_ref + cfg.position_gain_per_s * (x_ref - p);
  twist.tail<3>() = cfg.orientation_gain_per_s * rotation_error(r_des, frames.tip.linear());
  const Matrix6d J = Kinematics::jacobian(frames, p);
  // sigma_min >= epsilon  <=>  J J^T - epsilon^2 I is positive semi-definite. When a Cholesky
  // factorisation proves it, the DLS has no damping whatever sigma_min's exact value, so its
  // eigen-solve (the controller's largest cost) waits until state() asks for it.
  const Eigen::LLT<Matrix6d> above(J * J.transpose() - cfg.dls_epsilon * cfg.dls_epsilon * Matrix6d::Identity());
  DlsResult d;
  if (above.info() == Eigen::Success) {
    d = dls_solve_given_sigma(J, twist, cfg.dls_epsilon, cfg.dls_epsilon, cfg.dls_lambda_max);
    sigma_jacobian = J;
    sigma_known = false;
  } else {
    d = dls_solve(J, twist, cfg.dls_epsilon, cfg.dls_lambda_max);
    sigma_min = d.sigma_min;
    sigma_known = true;
  }
  flags.near_singularity = sigma_known && sigma_min < cfg.dls_epsilon;
  qd_cmd = d.qd;
  limit_joint_speeds();
  for (int i = 0; i < kNumJoints; ++i) motors[static_cast<std::size_t>(i)]->setVelocityTarget(qd_cmd[i], 1.0);
}

// The whole command scaled down, keeping its direction, until every joint is within its speed.
void SimArm::Impl::limit_joint_speeds() {
  double scale = 1.0;
  const ArmModel& m = kin.model();
  for (int i = 0; i < kNumJoints; ++i) {
    const double lim = std::min(cfg.max_joint_speed_radps, m.joints[static_cast<std::size_t>(i)].max_speed_radps);
    scale = std::min(scale, lim / std::max(std::abs(qd_cmd[i]), 1e-300));
  }
  flags.joint_speed_scaled = scale < 1.0;
  if (scale < 1.0) qd_cmd *= scale;
}

}  // namespace reach::sim
