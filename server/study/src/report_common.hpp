#pragma once
// What the three parts of the report share (report.cpp: the markdown and the files;
// report_checks.cpp: the paper's checks and the diagnostics; report_figures.cpp: the figures):
// numbers as the report prints them, the methods' names, and the figures by name. Internal to
// reach_study.
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "reach/study/report.hpp"
#include "reach/study/svg.hpp"

namespace reach::study::report_impl {

inline const double kNaN = std::numeric_limits<double>::quiet_NaN();
inline const char* const kMethodNames[] = {"Proposed", "DAV", "DV"};

inline std::string num(double v, int decimals = 2) { return std::isnan(v) ? "–" : svg::fmt(v, decimals); }
inline std::string pct(double v) { return std::isnan(v) ? "–" : svg::fmt(100 * v, 1) + " %"; }
inline std::string pval(double p) {
  if (std::isnan(p)) return "–";
  if (p < 0.001) return "< .001";
  std::string s = svg::fmt(p, 3);
  return s[0] == '0' ? s.substr(1) : s;  // APA style: no leading zero
}

// The figures that have their data, in the report's order, drawn but not yet written.
std::vector<std::pair<std::string, svg::Canvas>> figure_canvases(const ReportInputs& in, const Analysis& a);

}  // namespace reach::study::report_impl
