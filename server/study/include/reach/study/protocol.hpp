#pragma once
// The paper's protocol (method.md §9) on a cohort of virtual subjects, headless:
// per subject the calibration (4 blocks × 8 trials) and training, then the single-target task
// (8 targets, the same for the three methods, failed trials repeated) and the multi-target
// task (3 trials × 3 targets, the same for the three methods), each method in the subject's
// counter-balanced order, all through task::SessionRunner on simulated clocks. Subjects run in
// parallel; every number depends on (seed, subject) only, never on the thread count.
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "reach/core/velocity.hpp"
#include "reach/eeg/virtual_subject.hpp"
#include "reach/study/tables.hpp"

namespace reach::study {

struct StudyConfig {
  int subjects = 10;              // virtual subjects 1..N of the cohort (eeg::VirtualSubjectConfig::for_subject)
  std::uint64_t seed = 1;         // method orders, targets, calibration orders, EEG noise
  int jobs = 2;                   // worker threads (subjects in parallel)
  double window_s = 1.0;          // decoder window d
  std::string epoch_filter = "causal";  // calibration epochs: "causal" or "zero_phase" (core::EpochFilter)
  int single_targets = 8;
  int multi_trials = 3;
  bool keep_steps = true;         // the step table (figures, steps.csv)
  // How the virtual subjects look for the target: the paper's subjects' runs along one axis by
  // default (eeg::TaskGaze), or today's larger-error rule.
  eeg::GazePath gaze_path = eeg::GazePath::axis_runs;
  eeg::CohortSpec cohort;         // the virtual cohort the subjects are drawn from
  // Called after each finished session (7 per subject: calibration + 6 tasks), from a worker
  // thread, serialised: (sessions done, sessions in all).
  std::function<void(int, int)> progress;
  void validate() const;          // throws InvalidArgument naming the field
};

// Counter-balancing: a seeded Williams design for three methods (both 3×3 Latin squares = the
// six orders, shuffled by the seed); subject i (0-based) gets order i mod 6.
std::array<core::ControlMethod, 3> method_order(std::uint64_t seed, int subject_index);

struct SubjectData {
  SubjectRow info;
  std::vector<TrialRow> trials;   // single then multi, in the order they ran
  std::vector<StepRow> steps;
  Eigen::MatrixXd features_high, features_low;  // (n, 2) raw [ρ, α] of the calibration (Fig. 5a)
  Eigen::VectorXd calib_d_high, calib_d_low;    // d (eq. 7) of those windows under the trained model
  double experiment_time_s = 0;   // simulated session time, calibration included
};

struct StudyResult {
  StudyConfig config;
  std::vector<SubjectData> subjects;
  std::vector<TrialRow> all_trials() const;
  std::vector<StepRow> all_steps() const;
  std::vector<SubjectRow> all_subjects() const;
  double experiment_time_s() const;
};

// One subject (0-based index): deterministic in (config.seed, index).
SubjectData run_subject(const StudyConfig& config, int index);
// The whole cohort on config.jobs threads. The first error of a subject is rethrown.
StudyResult run_study(const StudyConfig& config);

std::string subject_label(int index);  // "S01", …

}  // namespace reach::study
