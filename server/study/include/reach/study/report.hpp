#pragma once
// The study's outputs: report.md (Tables I–III, ANOVA, pairwise tests, the paper's numbers
// beside ours, where the cohort agrees and where not), trials.csv, steps.csv, subjects.csv and
// figures/*.svg, plus the --json summary. Everything here reads tables only (no simulator), and
// nothing here depends on the wall clock: the same tables give the same bytes.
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

std::string report_markdown(const ReportInputs& in, const Analysis& a);

// The figures, SVG documents (name → text): fig5a_features, fig5b_accuracy, fig7_trajectories,
// fig8_speed_velocity, fig10_metrics, fig11_deceleration_failures. Figures without their data
// are left out.
std::vector<std::pair<std::string, std::string>> figures(const ReportInputs& in, const Analysis& a);

// Writes report.md, trials.csv, steps.csv, subjects.csv, figures/*.svg into dir (created).
// Throws Error("study.io", …) when a file cannot be written.
void write_report(const std::string& dir, const ReportInputs& in, const Analysis& a);

// Issue 8 §2: {"methods": {m: {8 metrics}}, "anova": {metric: {"F", "p"}}, "wall_s"}; NaN → null.
// p is the reported one (Greenhouse–Geisser corrected where sphericity was rejected).
nlohmann::json summary_json(const Analysis& a, double wall_s);

}  // namespace reach::study
