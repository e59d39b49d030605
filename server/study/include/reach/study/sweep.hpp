#pragma once
// The study at several values of one parameter of the virtual cohort (the same seeds, targets
// and orders at every value), to show what the proposed method needs to pay off: how separable
// and how confident the brightness posteriors must be before the paper's orderings appear.
// `reach experiment --sweep PARAM=V1,V2,...`.
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "reach/study/analysis.hpp"
#include "reach/study/protocol.hpp"

namespace reach::study {

// The cohort parameters a sweep can set (eeg::SubjectParams of CohortSpec::base).
const std::vector<std::string>& sweep_parameters();  // brightness_ratio, ssvep_uv, ssvep_modulation

struct SweepConfig {
  StudyConfig study;            // subjects, seed, jobs, ... and the cohort the values modify
  std::string parameter;
  std::vector<double> values;   // at least one; each must be valid for the parameter
  // Called after each finished point (points done, points in all), from the caller's thread.
  std::function<void(int, int)> progress;
  void validate() const;        // InvalidArgument naming "parameter" or the value
};

// "brightness_ratio=1.2,2.5" → parameter and values; InvalidArgument naming --sweep.
SweepConfig parse_sweep(const std::string& text, StudyConfig study);

struct SweepPoint {
  double value = 0;
  double cca_accuracy = 0, brightness_accuracy = 0;  // offline, means over subjects
  double mean_d_m = 0, mean_v_cons_px_s = 0;         // calibration, means over subjects
  Analysis analysis;
  double deceleration_chance = 0;                    // as in the study's report
  // d of the calibration windows (bright, dim) and of the proposed method's decoded online steps
  // far from (> 120 px) and near the target: the histogram figure.
  std::vector<double> d_calib_high, d_calib_low, d_far, d_near;
  double far_speed_px_s = 0;                         // the proposed method's mean speed far away
  // The gap between d_m and the online bright windows' d, decomposed: the proposed method's
  // decoded steps on a bright stimulus with a steady gaze, and those whose window held a switch
  // (their share of the bright steps beside it).
  double bright_steady_d = 0, bright_switch_d = 0, bright_switch_share = 0;
  double bright_steady_correct_d = 0;  // the steady ones decoded as the gazed class (as d_m counts)
};

struct SweepResult {
  SweepConfig config;
  std::vector<SweepPoint> points;
};

SweepResult run_sweep(const SweepConfig& config);

// Whether a paper's ordering holds at a point with p < .05: the proposed method better than
// both others by the means, the ANOVA p < .05 and both pairwise Holm-adjusted p < .05. For
// deceleration (DAV and DV are 0 by construction): success above 50 % and twice chance.
struct OrderingAtPoint {
  std::string key;  // single_reaching_time_s, multi_reaching_time_s, single_last4_distance_px, deceleration_success
  bool holds = false;
};
std::vector<OrderingAtPoint> paper_orderings(const SweepPoint& point);

// {"sweep": {"parameter", "subjects", "seed", "points": [{"value", "brightness_accuracy",
// "cca_accuracy", "methods", "anova", "orderings", ...}], "lowest_brightness_accuracy":
// {ordering: the lowest offline brightness accuracy of the points where it holds, or null}},
// "wall_s"}.
nlohmann::json sweep_json(const SweepResult& result, double wall_s);

// sweep.md, and figures/sweep_metrics and figures/sweep_d_histograms as SVG and PNG, into dir.
void write_sweep_report(const std::string& dir, const SweepResult& result);

}  // namespace reach::study
