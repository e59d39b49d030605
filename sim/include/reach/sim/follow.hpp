#pragma once
// Drive an arm the way a session does: one speedl every command period with a constant tool
// velocity, and sample the TCP at a fixed rate (used by `reach arm --follow` and the tests).
#include <vector>

#include "reach/sim/robot_arm.hpp"

namespace reach::sim {

struct TracePoint {
  double t_s = 0.0;
  double x_m = 0.0, y_m = 0.0, z_m = 0.0;
  double tilt_rad = 0.0;
};

struct FollowOptions {
  double seconds = 5.0;
  double command_period_s = 0.5;
  double trace_rate_hz = 50.0;
  double accel_mps2 = kDefaultToolAccel_mps2;
};

// v_base_mps: (vx, vy) of the tool in the base frame. The trace starts with the state at t = 0.
std::vector<TracePoint> follow_constant_velocity(RobotArm& arm, const Eigen::Vector2d& v_base_mps,
                                                 const FollowOptions& options = {});

}  // namespace reach::sim
