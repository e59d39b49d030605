#include "reach/core/velocity.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "reach/core/errors.hpp"

namespace reach::core {
namespace {

void check_class(int class_index) { require_within("class_index", class_index, 0, 3); }

void check_speed(const char* name, double v) {
  if (!(v >= 0.0 && std::isfinite(v))) throw InvalidArgument(name, detail::to_text(v) + " px/s", "finite speed >= 0");
}

double cube(double x) { return x * x * x; }

}  // namespace

SpeedFunction::SpeedFunction(double sigma, double v_low_px_s, double v_high_px_s)
    : sigma_(sigma), v_low_(v_low_px_s), v_high_(v_high_px_s) {
  // Both cubics divide by σ + 1 and 1 − σ.
  if (!(sigma > -1.0 && sigma < 1.0)) throw InvalidArgument("sigma", detail::to_text(sigma), "(-1, 1)");
  if (!(v_low_px_s > 0.0 && std::isfinite(v_low_px_s)))
    throw InvalidArgument("v_low_px_s", detail::to_text(v_low_px_s), "a finite speed > 0 px/s");
  if (!(v_high_px_s > v_low_px_s && std::isfinite(v_high_px_s)))
    throw InvalidArgument("v_high_px_s", detail::to_text(v_high_px_s),
                          "a finite speed > v_low_px_s = " + detail::to_text(v_low_px_s));
}

double SpeedFunction::f_low(double d) const { return v_mid() + (v_low_ - v_mid()) * cube((sigma_ - d) / (sigma_ + 1.0)); }

double SpeedFunction::f_high(double d) const {
  return v_mid() + (v_high_ - v_mid()) * cube((d - sigma_) / (1.0 - sigma_));
}

double SpeedFunction::operator()(double d) const {
  require_within("d", d, -1.0, 1.0);
  if (d < sigma_) return f_low(d);
  if (d > sigma_) return f_high(d);
  return v_mid();
}

double constant_speed(const SpeedFunction& speed, double d_m) {
  require_within("d_m", d_m, -1.0, 1.0);
  return speed.f_high(d_m);
}

Eigen::Vector2d direction_velocity(int class_index, double speed_px_s) {
  check_class(class_index);
  check_speed("speed_px_s", speed_px_s);
  switch (class_index) {
    case 0: return {0.0, -speed_px_s};  // up: y grows downwards
    case 1: return {speed_px_s, 0.0};
    case 2: return {0.0, speed_px_s};
    default: return {-speed_px_s, 0.0};
  }
}

Eigen::Vector2d attenuated_velocity(const Eigen::Vector2d& previous_velocity, int previous_class, int class_index,
                                    const Eigen::Vector2d& v_d) {
  check_class(class_index);
  if (class_index == previous_class) return v_d;
  return previous_velocity - previous_velocity / 4.0 + v_d;
}

void VelocityLaw::reset() {
  velocity_.setZero();
  previous_class_ = -1;
  last_speed_ = 0.0;
}

Eigen::Vector2d VelocityLaw::advance(int class_index, double speed_px_s, bool attenuate) {
  last_speed_ = speed_px_s;
  const Eigen::Vector2d v_d = direction_velocity(class_index, speed_px_s);
  velocity_ = attenuate ? attenuated_velocity(velocity_, previous_class_, class_index, v_d) : v_d;
  previous_class_ = class_index;
  return velocity_;
}

ProposedLaw::ProposedLaw(SpeedFunction speed) : speed_(speed) {}

Eigen::Vector2d ProposedLaw::step(int class_index, double d) { return advance(class_index, speed_(d), true); }

ConstantSpeedLaw::ConstantSpeedLaw(double v_cons_px_s, bool attenuates) : v_cons_(v_cons_px_s), attenuates_(attenuates) {
  check_speed("v_cons_px_s", v_cons_px_s);
}

Eigen::Vector2d ConstantSpeedLaw::step(int class_index, double /*d*/) {
  return advance(class_index, v_cons_, attenuates_);
}

std::unique_ptr<VelocityLaw> make_velocity_law(ControlMethod method, const SpeedFunction& speed, double v_cons_px_s) {
  switch (method) {
    case ControlMethod::proposed: return std::make_unique<ProposedLaw>(speed);
    case ControlMethod::dav: return std::make_unique<DavLaw>(v_cons_px_s);
    case ControlMethod::dv: return std::make_unique<DvLaw>(v_cons_px_s);
  }
  throw InvalidArgument("method", std::to_string(static_cast<int>(method)), "proposed | dav | dv");
}

namespace {
void check_workspace(const Workspace& w) {
  if (!(w.width_px > 0.0 && std::isfinite(w.width_px)))
    throw InvalidArgument("width_px", detail::to_text(w.width_px), "a finite width > 0 px");
  if (!(w.height_px > 0.0 && std::isfinite(w.height_px)))
    throw InvalidArgument("height_px", detail::to_text(w.height_px), "a finite height > 0 px");
}
void check_mapping(const RobotMapping& m) {
  check_workspace(m.screen);
  if (!(m.robot_width_mm > 0.0 && std::isfinite(m.robot_width_mm)))
    throw InvalidArgument("robot_width_mm", detail::to_text(m.robot_width_mm), "a finite width > 0 mm");
  if (!(m.robot_height_mm > 0.0 && std::isfinite(m.robot_height_mm)))
    throw InvalidArgument("robot_height_mm", detail::to_text(m.robot_height_mm), "a finite height > 0 mm");
}
}  // namespace

Eigen::Vector2d cursor_step(const Eigen::Vector2d& position_px, const Eigen::Vector2d& velocity_px_s, double dt_s,
                            const Workspace& workspace) {
  check_workspace(workspace);
  if (!(dt_s >= 0.0 && std::isfinite(dt_s))) throw InvalidArgument("dt_s", detail::to_text(dt_s), "finite >= 0 s");
  if (!position_px.allFinite() || !velocity_px_s.allFinite())
    throw InvalidArgument("position_px/velocity_px_s", "non-finite values", "finite values");
  const Eigen::Vector2d p = position_px + velocity_px_s * dt_s;
  return {std::clamp(p.x(), 0.0, workspace.width_px), std::clamp(p.y(), 0.0, workspace.height_px)};
}

Eigen::Vector2d robot_velocity(const Eigen::Vector2d& v, const RobotMapping& m) {
  check_mapping(m);
  return {-m.robot_height_mm * v.y() / m.screen.height_px, -m.robot_width_mm * v.x() / m.screen.width_px};
}

Eigen::Vector2d robot_position(const Eigen::Vector2d& p, const RobotMapping& m) {
  const Eigen::Vector2d centre(m.screen.width_px / 2.0, m.screen.height_px / 2.0);
  return m.robot_centre_mm + robot_velocity(p - centre, m);
}

}  // namespace reach::core
