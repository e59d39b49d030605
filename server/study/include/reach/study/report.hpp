#pragma once
// The study's outputs: report.md (Tables I–III, ANOVA, pairwise tests, the paper's numbers
// beside ours, where the cohort agrees and where not), trials.csv, steps.csv, subjects.csv and
// figures/*.svg, plus the --json summary. Everything here reads tables only (no simulator), and
// nothing here depends on the wall clock: the same tables give the same bytes.
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include "reach/study/analysis.hpp"
#include "reach/study/tables.hpp"

namespace reach::study {

struct ReportInputs {
  std::string title = "SSVEP Reach: the paper's experiment";
  std::string provenance;               // one line: how the data were obtained (cohort, seed, …)
  std::vector<SubjectRow> subjects;     // may be empty (no calibration table)
  std::vector<TrialRow> trials;
  std::vector<StepRow> steps;           // may be empty (no trajectory figures)
  std::string features_subject;         // whose calibration features Fig. 5a shows
  Eigen::MatrixXd features_high, features_low;  // (n, 2) raw [ρ, α]; may be empty
};

// The paper's numbers (method.md §10), NaN where the paper gives none.
struct PaperValue {
  const char* key;
  double proposed, dav, dv;
};
const std::vector<PaperValue>& paper_values();

// Chance level of "the last 4 speeds below v_cons" for the proposed method: per subject q⁴, q the
// fraction of its proposed single-target steps with speed < v_cons; the mean over subjects. NaN
// without steps or subjects.
double deceleration_chance(const ReportInputs& in);

// What lies behind a disagreement with the paper, measured from the step table (so the report
// says why a check does not hold). NaN where the steps or subjects are missing.
struct PhaseTimes {
  double approach_s = std::numeric_limits<double>::quiet_NaN();  // target shown → first within the 30 px hit radius
  double hold_s = std::numeric_limits<double>::quiet_NaN();      // first within it → the hit (4 steps inside)
  int n_targets = 0;                                             // hit targets these are the means over
};
struct Diagnostics {
  PhaseTimes phases[3][2];                // [method proposed/dav/dv][task single/multi], hits only
  double mean_v_cons_px_s;                // over subjects
  double proposed_far_speed_px_s;         // mean speed of its steps > 120 px from the target
  double proposed_far_confident_high;     // share of those steps with d > 0.5
  double proposed_near_below_v_cons;      // share of its steps within 120 px below v_cons
  double mean_brightness_accuracy;        // over subjects
};
Diagnostics diagnose(const ReportInputs& in);

// The paper's four checks, each with the reason when ours disagrees.
struct PaperCheck {
  std::string key;   // single_reaching_time_s, multi_reaching_time_s, single_last4_distance_px, deceleration_success
  bool agrees = false;
  std::string why;   // empty when it agrees; else what the diagnostics show, with the numbers
};
std::vector<PaperCheck> paper_checks(const ReportInputs& in, const Analysis& a);

std::string report_markdown(const ReportInputs& in, const Analysis& a);

// The figures, SVG documents (name → text): fig5a_features, fig5b_accuracy, fig7_trajectories,
// fig8_speed_velocity, fig10_metrics, fig11_deceleration_failures. Figures without their data
// are left out.
std::vector<std::pair<std::string, std::string>> figures(const ReportInputs& in, const Analysis& a);

// Writes report.md, trials.csv, steps.csv, subjects.csv, figures/*.svg and the same figures as *.png into dir (created).
// Throws Error("study.io", …) when a file cannot be written.
void write_report(const std::string& dir, const ReportInputs& in, const Analysis& a);

// The summary object: {"methods": {m: {8 metrics}}, "anova": {metric: {"F", "p"}}, "wall_s"};
// NaN → null. p is the reported one (Greenhouse–Geisser corrected where sphericity was rejected).
nlohmann::json summary_json(const Analysis& a, double wall_s);

}  // namespace reach::study
