#pragma once
// Where the virtual subjects looked, from the step table's gaze columns: how often the gaze
// switched stimulus per trial, and d in decoding windows with a steady gaze against windows
// that contain a switch. Steps without gaze (gaze −1 throughout: real people, recordings) give
// no numbers.
#include <array>
#include <limits>
#include <sstream>
#include <vector>

#include "reach/study/tables.hpp"

namespace reach::study {

struct GazeSummary {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  // [method proposed/dav/dv][task single/multi]: median over trials of the number of times the
  // gaze moved from one stimulus to another (saccades to nothing between them not counted).
  std::array<std::array<double, 2>, 3> median_switches{{{kNaN, kNaN}, {kNaN, kNaN}, {kNaN, kNaN}}};
  std::array<std::array<int, 2>, 3> n_trials{};
  // [method][bright 0 / dim 1 stimulus looked at]: decoded steps whose window had a steady gaze
  // on such a stimulus, and steps whose window contained a switch (any stimulus at its end).
  struct Split {
    int n_steady = 0, n_switch = 0;
    double d_steady = kNaN, d_switch = kNaN;
    double correct_steady = kNaN;  // share of steady windows decoded as the gazed class
    // Mean d of the steady windows decoded as the gazed class: like calibration's d_m, which
    // counts only correctly classified windows.
    double d_steady_correct = kNaN;
  };
  std::array<std::array<Split, 2>, 3> split{};
  bool any = false;  // some step had a gaze
};

GazeSummary summarise_gaze(const std::vector<StepRow>& steps);
// The report's section (nothing when no step had a gaze).
void gaze_section(std::ostringstream& md, const GazeSummary& g);

}  // namespace reach::study
