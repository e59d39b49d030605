#include "reach/sim/robot_factory.hpp"

#include "reach/core/errors.hpp"

namespace reach::sim {

std::unique_ptr<RobotArm> make_robot_arm(const RobotConfig& config) {
  if (config.kind == "sim") return std::make_unique<SimArm>(config.sim);
  if (config.kind == "ur") return std::make_unique<UrScriptArm>(config.ur);
  throw InvalidArgument("robot.kind", "'" + config.kind + "'", "sim | ur");
}

}  // namespace reach::sim
