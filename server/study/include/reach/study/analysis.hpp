#pragma once
// The analysis of a study from its table of trials alone (simulated or recorded from people):
// per subject and method the metrics of Tables I–III and Figs. 10–12, their means and SEMs over
// subjects, a one-way repeated-measures ANOVA across the three methods per metric and the
// pairwise paired t-tests (Holm-adjusted).
//
// Per-subject values (method.md §9):
// - single_reaching_time_s: mean reaching time of the single-target trials that hit;
// - single_final_distance_px, single_last4_distance_px: mean over the 8 targets, each target's
//   final attempt (its hit, or its last failed try);
// - multi_reaching_time_s: mean over the multi-target trials, a failed one counted as the limit;
// - multi_last4_distance_px: mean over the multi-target trials;
// - deceleration_success: fraction of the single-target hits whose last 4 speeds were all below
//   v_cons (0 by construction for DAV and DV, whose speed is v_cons);
// - failures: failed single-target attempts (count per subject);
// - tracking_error_mm / _norm: mean over the trials of each trial's mean tracking error.
// A subject missing a value for some method is left out of that metric's tests (listwise).
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "reach/study/stats.hpp"
#include "reach/study/tables.hpp"

namespace reach::study {

inline const std::vector<std::string>& methods() {
  static const std::vector<std::string> m{"proposed", "dav", "dv"};
  return m;
}

struct MetricResult {
  std::string key, label, unit;
  Eigen::MatrixXd values;           // (n_subjects, 3) in methods() order; NaN = no value
  std::vector<double> mean, sem;    // (3), over subjects with a value; NaN when none
  int n_complete = 0;               // subjects with a value for all three methods
  std::optional<RmAnova> anova;     // when n_complete ≥ 2
  std::vector<PairedT> pairwise;    // (proposed,dav), (proposed,dv), (dav,dv)
};

struct Analysis {
  std::vector<std::string> subjects;   // in first-appearance order of the table
  std::vector<MetricResult> metrics;   // keys listed above, in that order
  int n_trials = 0, n_aborted = 0;
  const MetricResult& metric(const std::string& key) const;  // throws InvalidArgument("metric", ...)
};

struct AnalysisParams {
  // A failed multi-target trial ran out of time: its reaching time counts as this limit
  // (right-censored) instead of being left out, which would make the method that fails most
  // look fastest (method.md §9: 3 targets within 200 s).
  double multi_time_limit_s = 200.0;
};

// trials: any order; rows with status "aborted" are counted and ignored. Throws
// InvalidArgument("trials", ...) for an empty table.
Analysis analyse(const std::vector<TrialRow>& trials, const AnalysisParams& params = {});

}  // namespace reach::study
