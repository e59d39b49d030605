#pragma once
// The robot a session drives: ur_rtde-like speedl / stopl, time advanced by the caller
// (an injected clock), and immutable state snapshots.
#include <cstdint>
#include <functional>

#include <Eigen/Geometry>

#include "reach/sim/ur5.hpp"

namespace reach::sim {

struct ArmFlags {
  bool moving = false;              // the commanded tool velocity is not zero
  bool at_boundary = false;         // the TCP target is held at the board rectangle's edge
  bool speed_capped = false;        // the last speedl asked for more than the speed cap
  bool joint_speed_scaled = false;  // the joint velocities were scaled down to the limit
  bool watchdog_tripped = false;    // no command within the watchdog limit: stopped
  bool near_singularity = false;    // sigma_min of the Jacobian below the DLS epsilon
  bool at_joint_limit = false;      // a joint within 0.01 rad of a position limit
  bool disconnected = false;        // a real robot's connection is down (state is the last known)
};

struct ArmState {
  double t_s = 0.0;
  Vector6d q_rad = Vector6d::Zero();
  Vector6d qd_radps = Vector6d::Zero();
  Eigen::Isometry3d tcp_pose = Eigen::Isometry3d::Identity();  // base frame
  Eigen::Vector3d tcp_velocity_mps = Eigen::Vector3d::Zero();
  Eigen::Vector3d reference_velocity_mps = Eigen::Vector3d::Zero();  // after accel limit, clamp
  double tilt_rad = 0.0;     // angle between the tool axis and straight down
  double sigma_min = 0.0;    // smallest singular value of the TCP Jacobian
  std::uint64_t boundary_clamps = 0;  // times a command was clamped at the board edge
  ArmFlags flags;
};

using SnapshotSink = std::function<void(const ArmState&)>;

class RobotArm {
public:
  virtual ~RobotArm() = default;
  // Tool velocity in the base frame; accelerates at accel_mps2 and keeps it for duration_s
  // (0 = until the next command), then decelerates to rest at the same acceleration.
  virtual void speedl(const Eigen::Vector3d& v_base_mps, double accel_mps2 = kDefaultToolAccel_mps2,
                      double duration_s = 0.0) = 0;
  // Decelerate the tool to rest at accel_mps2.
  virtual void stopl(double accel_mps2 = kDefaultStopAccel_mps2) = 0;
  // Advance the arm's time by dt_s (the caller's clock).
  virtual void step(double dt_s) = 0;
  virtual double time_s() const = 0;
  virtual ArmState state() const = 0;
  // Called with a snapshot every 1/rate_hz of arm time (for the 3D view and the recording).
  virtual void set_snapshot_sink(SnapshotSink sink, double rate_hz = kDefaultSnapshotRate_hz) = 0;

  void advance_to(double t_s) {
    if (t_s > time_s()) step(t_s - time_s());
  }
};

// The checks every RobotArm::speedl applies at its edge (finite, horizontal, accel and
// duration within the named limits); throws reach::InvalidArgument naming the parameter.
void check_speedl_arguments(const Eigen::Vector3d& v_base_mps, double accel_mps2, double duration_s);

}  // namespace reach::sim
