#pragma once
// Sub-commands of the `reach` program; each registers its options on the parent app and
// returns the function that runs it.
#include <functional>

namespace CLI {
class App;
}

namespace reach::app {

using Runner = std::function<int()>;
// Each sub-command lives in its own <name>_command.cpp and is listed in main.cpp.
Runner add_eval_command(CLI::App& app);
Runner add_calibrate_command(CLI::App& app);
Runner add_cohort_command(CLI::App& app);
Runner add_speed_command(CLI::App& app);
Runner add_arm_command(CLI::App& app);
Runner add_serve_command(CLI::App& app);
Runner add_experiment_command(CLI::App& app);
Runner add_export_command(CLI::App& app);

}  // namespace reach::app
