// `reach arm`: the simulated UR5 following a constant tool velocity the way a session drives it.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <numbers>
#include <sstream>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "cli_parse.hpp"
#include "commands.hpp"
#include "reach/core/errors.hpp"
#include "reach/sim/follow.hpp"
#include "reach/sim/sim_arm.hpp"

namespace reach::app {
namespace {

struct ArmArgs {
  std::string follow;
  double seconds = 5.0;
  std::string urdf;
  bool json = false;
};

Eigen::Vector2d parse_velocity_mmps(const std::string& s) {
  const char* allowed = "VX,VY: tool velocity in mm/s, base frame, e.g. 27,0";
  const std::vector<double> v = parse_number_list("--follow", s, allowed, 2);
  if (v.size() != 2) throw InvalidArgument("--follow", "'" + s + "'", allowed);
  return {v[0], v[1]};
}

int run(const ArmArgs& a) {
  const Eigen::Vector2d v_mmps = parse_velocity_mmps(a.follow);
  require_within("--seconds", a.seconds, 0.0, 3600.0);
  sim::SimArmConfig cfg;
  cfg.urdf_path = a.urdf;
  const auto wall0 = std::chrono::steady_clock::now();
  sim::SimArm arm(cfg);
  sim::FollowOptions o;
  o.seconds = a.seconds;
  o.command_period_s = 0.5;
  o.trace_rate_hz = 50.0;
  const std::vector<sim::TracePoint> trace = sim::follow_constant_velocity(arm, v_mmps / 1000.0, o);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  const sim::ArmState end = arm.state();
  if (end.boundary_clamps > 0)
    std::cerr << "arm: the command was clamped at the board edge " << end.boundary_clamps << " time(s)\n";
  if (end.flags.speed_capped)
    std::cerr << "arm: the speed was capped at " << cfg.max_tool_speed_mps * 1000.0 << " mm/s\n";
  const double deg = 180.0 / std::numbers::pi;
  const sim::Board& b = cfg.board;
  if (a.json) {
    nlohmann::json j;
    nlohmann::json& t = j["trace"] = nlohmann::json::array();
    for (const sim::TracePoint& p : trace)
      t.push_back({{"t", std::round(p.t_s * 1e6) / 1e6}, {"x", p.x_m * 1000.0}, {"y", p.y_m * 1000.0}, {"z", p.z_m * 1000.0},
                   {"tilt_deg", p.tilt_rad * deg}});
    j["wall_s"] = wall_s;
    j["board"] = {{"x_min", b.x_min_m * 1000.0}, {"x_max", b.x_max_m * 1000.0}, {"y_min", b.y_min_m * 1000.0},
                  {"y_max", b.y_max_m * 1000.0}};
    std::cout << j.dump() << "\n";
    return 0;
  }
  std::printf("%8s %10s %10s %10s %10s\n", "t", "x", "y", "z", "tilt_deg");
  for (const sim::TracePoint& p : trace)
    std::printf("%8.3f %10.3f %10.3f %10.3f %10.5f\n", p.t_s, p.x_m * 1000.0, p.y_m * 1000.0, p.z_m * 1000.0,
                p.tilt_rad * deg);
  std::printf("board: x %.1f..%.1f mm, y %.1f..%.1f mm (base frame)\n", b.x_min_m * 1000.0, b.x_max_m * 1000.0,
              b.y_min_m * 1000.0, b.y_max_m * 1000.0);
  std::printf("wall_s: %.4f\n", wall_s);
  return 0;
}

}  // namespace

Runner add_arm_command(CLI::App& app) {
  auto args = std::make_shared<ArmArgs>();
  CLI::App* cmd = app.add_subcommand(
      "arm", "Simulated UR5: start at the board centre, follow a constant tool velocity (one speedl every 0.5 s) "
             "and print the TCP trace at 50 Hz");
  cmd->add_option("--follow", args->follow, "VX,VY: tool velocity in mm/s, UR base frame, e.g. 27,0")->required();
  cmd->add_option("--seconds", args->seconds, "How long to follow, in seconds")->capture_default_str();
  cmd->add_option("--urdf", args->urdf, "The UR5 URDF (default sim/urdf/ur5.urdf)");
  cmd->add_flag("--json", args->json,
                "Print {\"trace\": [{t, x, y, z, tilt_deg}...], \"wall_s\", \"board\": {x_min, x_max, y_min, y_max}} "
                "(s, mm, deg)");
  return [args] { return run(*args); };
}

}  // namespace reach::app
