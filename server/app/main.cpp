// reach: the SSVEP Reach command-line program.
#include <iostream>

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
  const reach::app::Runner run_eval = reach::app::add_eval_command(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    if (app.got_subcommand("eval")) return run_eval();
  } catch (const reach::Error& e) {
    std::cerr << "reach: error [" << e.code() << "]: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "reach: error: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
