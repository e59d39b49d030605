// reach: the SSVEP Reach command-line program.
#include <iostream>
#include <map>
#include <string>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "reach/core/errors.hpp"

#ifndef REACH_VERSION
#define REACH_VERSION "0.0.0"
#endif

int main(int argc, char** argv) {
  CLI::App app{"SSVEP Reach: brain-controlled robot reaching (SSVEP decoding, velocity modulation)"};
  app.set_version_flag("--version", REACH_VERSION);
  app.require_subcommand(1);
  // One entry per sub-command: its name and the runner its add_*_command returned.
  std::map<std::string, reach::app::Runner> commands;
  commands["eval"] = reach::app::add_eval_command(app);
  commands["calibrate"] = reach::app::add_calibrate_command(app);
  commands["cohort"] = reach::app::add_cohort_command(app);
  commands["speed"] = reach::app::add_speed_command(app);
  commands["arm"] = reach::app::add_arm_command(app);
  commands["serve"] = reach::app::add_serve_command(app);
  commands["experiment"] = reach::app::add_experiment_command(app);
  commands["export"] = reach::app::add_export_command(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // Every usage error has the form of every other error, and exit status 2.
    std::string help = "reach --help";
    for (const auto& [name, run] : commands)
      if (app.got_subcommand(name)) help = "reach " + name + " --help";
    std::cerr << "reach: error [cli.usage]: " << e.what() << " (" << help << " lists the options)\n";
    return 2;
  }
  try {
    for (const auto& [name, run] : commands)
      if (app.got_subcommand(name)) return run();
  } catch (const reach::Error& e) {
    std::cerr << "reach: error [" << e.code() << "]: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "reach: error: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
