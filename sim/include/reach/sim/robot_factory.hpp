#pragma once
// Which robot a session drives, chosen by configuration: the simulated arm (the default) or a
// real UR at a given address.
#include <memory>
#include <string>

#include "reach/sim/sim_arm.hpp"
#include "reach/sim/ur_script_arm.hpp"

namespace reach::sim {

struct RobotConfig {
  std::string kind = "sim";  // "sim" | "ur"
  SimArmConfig sim;
  UrScriptArmConfig ur;      // used when kind == "ur"; ur.host is the robot's address
};

// Throws reach::InvalidArgument("robot.kind", ...) for an unknown kind, and what the chosen
// arm's constructor throws (a bad field, an unreachable robot).
std::unique_ptr<RobotArm> make_robot_arm(const RobotConfig& config);

}  // namespace reach::sim
