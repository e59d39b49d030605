#include <cmath>

#include "reach/core/errors.hpp"
#include "reach/sim/follow.hpp"

namespace reach::sim {

std::vector<TracePoint> follow_constant_velocity(RobotArm& arm, const Eigen::Vector2d& v_base_mps,
                                                 const FollowOptions& o) {
  require_within("seconds", o.seconds, 0.0, kMaxDuration_s);
  require_within("command_period_s", o.command_period_s, 1e-3, 10.0);
  require_within("trace_rate_hz", o.trace_rate_hz, 1e-3, 1000.0);
  const double t0 = arm.time_s();
  const auto n_samples = static_cast<long>(std::floor(o.seconds * o.trace_rate_hz + 1e-9));
  std::vector<TracePoint> trace;
  trace.reserve(static_cast<std::size_t>(n_samples) + 1);
  long next_command = 0;
  const Eigen::Vector3d v(v_base_mps.x(), v_base_mps.y(), 0.0);
  for (long k = 0; k <= n_samples; ++k) {
    const double t = static_cast<double>(k) / o.trace_rate_hz;
    // Commands due up to this sample, each sent at its own time (one per command period).
    while (static_cast<double>(next_command) * o.command_period_s <= t + 1e-9 &&
           static_cast<double>(next_command) * o.command_period_s < o.seconds) {
      arm.advance_to(t0 + static_cast<double>(next_command) * o.command_period_s);
      arm.speedl(v, o.accel_mps2, o.command_period_s);
      ++next_command;
    }
    arm.advance_to(t0 + t);
    const ArmState s = arm.state();
    trace.push_back({s.t_s - t0, s.tcp_pose.translation().x(), s.tcp_pose.translation().y(),
                     s.tcp_pose.translation().z(), s.tilt_rad});
  }
  return trace;
}

}  // namespace reach::sim
