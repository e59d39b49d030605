#pragma once
// A real UR driven over its real-time interface: URScript lines (`speedl`, `stopl`,
// `set_tcp`) go out on one TCP connection, which streams the robot's state packets back (125 Hz
// on CB3). The same RobotArm interface as the simulated arm; time is the caller's clock.
// Off by default: a session selects it by configuration with the robot's address.
#include <memory>
#include <string>

#include "reach/sim/board.hpp"
#include "reach/sim/robot_arm.hpp"

namespace reach::sim {

inline constexpr int kUrRealtimePort = 30003;

struct UrScriptArmConfig {
  std::string host;                           // the robot's IPv4 address, e.g. "192.168.1.10"
  int port = kUrRealtimePort;
  double connect_timeout_s = 2.0;
  double reconnect_interval_s = 1.0;          // between reconnection attempts while down
  double watchdog_s = kDefaultWatchdog_s;     // no command for this long while moving: stopl
  double stop_accel_mps2 = kDefaultStopAccel_mps2;
  double max_tool_speed_mps = kDefaultMaxToolSpeed_mps;
  double pen_length_m = kDefaultPenLength_m;  // sent as the robot's TCP (set_tcp) on connect
  Board board;
  double board_margin_m = 0.0;

  void validate() const;  // throws reach::InvalidArgument naming the field
};

// Not thread-safe: one owner calls it. While the connection is down commands are dropped, the
// state keeps the last packet and flags.disconnected is set; step() retries every
// reconnect_interval_s of the caller's clock.
class UrScriptArm final : public RobotArm {
public:
  // Connects; throws reach::Error("robot.unreachable") when the first connection fails.
  explicit UrScriptArm(UrScriptArmConfig config);
  ~UrScriptArm() override;  // sends stopl and closes
  UrScriptArm(const UrScriptArm&) = delete;
  UrScriptArm& operator=(const UrScriptArm&) = delete;

  void speedl(const Eigen::Vector3d& v_base_mps, double accel_mps2 = kDefaultToolAccel_mps2,
              double duration_s = 0.0) override;
  void stopl(double accel_mps2 = kDefaultStopAccel_mps2) override;
  // Reads the state packets that arrived, runs the watchdog, the board check and reconnection.
  void step(double dt_s) override;
  double time_s() const override;
  ArmState state() const override;
  void set_snapshot_sink(SnapshotSink sink, double rate_hz = kDefaultSnapshotRate_hz) override;

  std::uint64_t packets_received() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace reach::sim
