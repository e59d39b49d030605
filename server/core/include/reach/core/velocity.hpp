#pragma once
// The brain-actuated speed and the velocity laws (paper eq. 9–13).
// Screen axes everywhere: origin top-left of the cursor workspace, x right, y down, pixels.
// Class indices are 0-based like Decision::class_index: 0 = paper class 1 (up, 7 Hz),
// 1 = right (8 Hz), 2 = down (9 Hz), 3 = left (12 Hz).
#include <memory>
#include <string>

#include <Eigen/Core>

namespace reach::core {

// Eq. 9 with S-shaped cubics:
//   f_l(d) = v_m + (v_l − v_m)·((σ − d)/(σ + 1))³ for d < σ,
//   f_h(d) = v_m + (v_h − v_m)·((d − σ)/(1 − σ))³ for d > σ, v = v_m at d = σ.
class SpeedFunction {
public:
  // sigma: threshold σ in (−1, 1); v_low_px_s < v_high_px_s, both > 0 (px/s).
  explicit SpeedFunction(double sigma = 0.0, double v_low_px_s = 18.0, double v_high_px_s = 36.0);

  double operator()(double d) const;  // d ∈ [−1, 1] → speed, px/s
  double f_low(double d) const;       // the low branch's cubic (any d)
  double f_high(double d) const;      // the high branch's cubic (any d)

  double sigma() const { return sigma_; }
  double v_low() const { return v_low_; }
  double v_mid() const { return 0.5 * (v_low_ + v_high_); }
  double v_high() const { return v_high_; }

private:
  double sigma_, v_low_, v_high_;
};

// v_cons = f_h(d_m) (eq. 13): the cubic of the high branch evaluated at d_m ∈ [−1, 1]
// (below σ the same cubic continues under v_m).
double constant_speed(const SpeedFunction& speed, double d_m);

// Eq. 10: velocity (px/s) of speed v in the direction of class_index (0..3).
Eigen::Vector2d direction_velocity(int class_index, double speed_px_s);

// Eq. 11: v̂_c = v_d if class_index == previous_class, else v̂'_c − v̂'_c/4 + v_d.
// previous_class < 0 (no previous step) counts as a change of class.
Eigen::Vector2d attenuated_velocity(const Eigen::Vector2d& previous_velocity, int previous_class, int class_index,
                                    const Eigen::Vector2d& v_d);

// One control method (proposed, DAV or DV): turns each step's decision into the cursor velocity.
class VelocityLaw {
public:
  virtual ~VelocityLaw() = default;
  // class_index: predicted class 0..3; d: posterior difference of eq. 7 in [−1, 1] (ignored by
  // the constant-speed methods). Returns v̂_c, px/s, and remembers it for the next step.
  virtual Eigen::Vector2d step(int class_index, double d) = 0;
  virtual std::string name() const = 0;
  void reset();
  const Eigen::Vector2d& velocity() const { return velocity_; }
  int previous_class() const { return previous_class_; }
  double last_speed() const { return last_speed_; }  // px/s, the v of the last step

protected:
  // One step at speed v: eq. 10, then eq. 11 when `attenuate`; remembered for the next step.
  Eigen::Vector2d advance(int class_index, double speed_px_s, bool attenuate);

private:
  Eigen::Vector2d velocity_ = Eigen::Vector2d::Zero();
  int previous_class_ = -1;
  double last_speed_ = 0.0;
};

// Proposed: eq. 9–11, speed from d.
class ProposedLaw final : public VelocityLaw {
public:
  explicit ProposedLaw(SpeedFunction speed);
  Eigen::Vector2d step(int class_index, double d) override;
  std::string name() const override { return "proposed"; }

private:
  SpeedFunction speed_;
};

// The constant-speed methods, v_cons whatever d: DAV (eq. 10–11) attenuates on a change of
// class, DV (eq. 10 only) does not.
class ConstantSpeedLaw : public VelocityLaw {
public:
  Eigen::Vector2d step(int class_index, double d) override;
  std::string name() const override { return attenuates_ ? "dav" : "dv"; }

protected:
  ConstantSpeedLaw(double v_cons_px_s, bool attenuates);  // throws InvalidArgument for v ≤ 0

private:
  double v_cons_;
  bool attenuates_;
};

class DavLaw final : public ConstantSpeedLaw {
public:
  explicit DavLaw(double v_cons_px_s) : ConstantSpeedLaw(v_cons_px_s, true) {}
};

class DvLaw final : public ConstantSpeedLaw {
public:
  explicit DvLaw(double v_cons_px_s) : ConstantSpeedLaw(v_cons_px_s, false) {}
};

enum class ControlMethod { proposed, dav, dv };
std::unique_ptr<VelocityLaw> make_velocity_law(ControlMethod method, const SpeedFunction& speed, double v_cons_px_s);

// The cursor workspace on the screen (w_w × w_h px), and its mapping to the robot's.
struct Workspace {
  double width_px = 1060.0;   // w_w
  double height_px = 620.0;   // w_h
};

// p ← p + v̂·Δt, clamped to [0, width] × [0, height]. p: px, v: px/s, dt_s: s (default step 0.5 s).
Eigen::Vector2d cursor_step(const Eigen::Vector2d& position_px, const Eigen::Vector2d& velocity_px_s, double dt_s,
                            const Workspace& workspace = {});

struct RobotMapping {
  Workspace screen{};
  double robot_width_mm = 803.0;   // W_w, along robot y
  double robot_height_mm = 470.0;  // W_h, along robot x
  Eigen::Vector2d robot_centre_mm = Eigen::Vector2d::Zero();  // robot (x, y) of the workspace centre
};

// Eq. 12: v_ax = −W_h·v_y / w_h, v_ay = −W_w·v_x / w_w. Screen px/s → robot (x, y) mm/s.
Eigen::Vector2d robot_velocity(const Eigen::Vector2d& cursor_velocity_px_s, const RobotMapping& mapping = {});

// The cursor position mapped the same way about the workspace centres: screen px → robot mm.
Eigen::Vector2d robot_position(const Eigen::Vector2d& cursor_px, const RobotMapping& mapping = {});

}  // namespace reach::core
