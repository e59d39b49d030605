#pragma once
// The study's data as flat tables: one row per trial (the input of the analysis), one per 0.5 s
// step (figures), one per subject (calibration). Any source can fill them: the simulated study,
// a database of real sessions, a CSV written earlier. CSV numbers are printed with 17
// significant digits, so a table read back is bit-identical to the one written.
#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "reach/core/step.hpp"
#include "reach/task/session.hpp"

namespace reach::study {

// A trial of the study's table: its metrics and who made it.
struct TrialRow : task::TrialMetrics {
  std::string subject;                 // any label ("S01", a database id)
  std::string method;                  // "proposed" | "dav" | "dv"
  std::string task;                    // "single" | "multi"
  int order = 0;                       // position of this method in the subject's order (0..2)
  int trial_index = 0, attempt = 0;
};

TrialRow trial_row(const std::string& subject, int order, const task::TrialInfo& info, const task::TrialMetrics& m);

// A step of the study's table: the step and who made it.
struct StepRow : core::Step {
  std::string subject, method, task;
};

StepRow step_row(const std::string& subject, const std::string& method, const std::string& task, const core::Step& s);

struct SubjectRow {
  std::string subject;
  std::uint64_t subject_seed = 0;      // the virtual subject (0 for a real person)
  std::string method_order;            // "dav,proposed,dv"
  double cca_accuracy = 0, brightness_accuracy = 0;  // [0, 1]
  int n_components = 0;
  double sigma = 0, d_m = 0, v_cons_px_s = 0;
  int n_high = 0, n_low = 0;           // feature windows (Fig. 5a)
};

void write_trials_csv(std::ostream& out, const std::vector<TrialRow>& rows);
// subject, method, task, trial_index, attempt, then the step columns (below).
void write_steps_csv(std::ostream& out, const std::vector<StepRow>& rows);

// The one CSV layout of steps, for every file that holds them (the study's steps.csv, the
// service's trials.csv): the caller's context columns, then k and core::step_fields() in their
// order (rho as rho_0..rho_3, empty for a skipped step). Lines end with "\n".
void write_step_csv_header(std::ostream& out, const std::vector<std::string>& context);
void write_step_csv_row(std::ostream& out, const std::vector<std::string>& context, const core::Step& s);
void write_subjects_csv(std::ostream& out, const std::vector<SubjectRow>& rows);
// Reads what write_trials_csv wrote (header required; columns by name, extra columns ignored).
// Throws DataError("trials_csv", ...) naming the line of a bad row.
std::vector<TrialRow> read_trials_csv(std::istream& in);

// 17 significant digits ("%.17g"), "" for nullopt: the CSV cells.
std::string number(double v);

}  // namespace reach::study
