// `reach speed --sigma S --d D1,D2,...`: the brain-actuated speed of eq. 9 (method.md §6),
// one "d speed" pair a line, for checking the curve.
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "cli_parse.hpp"
#include "commands.hpp"
#include "reach/core/errors.hpp"
#include "reach/core/velocity.hpp"

namespace reach::app {
namespace {

struct SpeedArgs {
  double sigma = 0.0;
  std::string d_list;
  double v_low_px_s = 18.0;
  double v_high_px_s = 36.0;
};

int run(const SpeedArgs& a) {
  const core::SpeedFunction speed(a.sigma, a.v_low_px_s, a.v_high_px_s);
  const std::vector<double> ds = parse_number_list("--d", a.d_list, "comma-separated numbers in [-1, 1]");
  std::vector<double> vs;
  for (const double d : ds) vs.push_back(speed(d));  // all checked before anything is printed
  std::cout << std::setprecision(12);
  for (std::size_t i = 0; i < ds.size(); ++i) std::cout << ds[i] << " " << vs[i] << "\n";
  return 0;
}

}  // namespace

Runner add_speed_command(CLI::App& app) {
  auto args = std::make_shared<SpeedArgs>();
  CLI::App* cmd = app.add_subcommand("speed", "Print the brain-actuated speed v(d) of eq. 9: one 'd speed' pair a line");
  cmd->add_option("--sigma", args->sigma, "Threshold sigma in (-1, 1)")->required();
  cmd->add_option("--d", args->d_list, "Posterior differences d in [-1, 1], comma-separated (e.g. --d=-1,0,1)")
      ->required();
  cmd->add_option("--v-low", args->v_low_px_s, "Lowest speed v_l, px/s")->capture_default_str();
  cmd->add_option("--v-high", args->v_high_px_s, "Highest speed v_h, px/s")->capture_default_str();
  return [args] { return run(*args); };
}

}  // namespace reach::app
