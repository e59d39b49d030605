#pragma once
// Sub-commands of the `reach` program; each registers its options on the parent app and
// returns the function that runs it.
#include <functional>

namespace CLI {
class App;
}

namespace reach::app {

using Runner = std::function<int()>;
Runner add_eval_command(CLI::App& app);

}  // namespace reach::app
