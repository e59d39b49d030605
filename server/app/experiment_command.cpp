// `reach experiment`: the paper's whole experiment on the virtual cohort, headless: calibration,
// single- and multi-target tasks with the three methods per subject, subjects in parallel, then
// the analysis (tables, RM-ANOVA, figures, report.md) into --out; or that study at each value of
// a cohort parameter (--sweep).
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <mutex>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "reach/core/errors.hpp"
#include "reach/db/store.hpp"
#include "reach/study/analysis.hpp"
#include "reach/study/protocol.hpp"
#include "reach/study/report.hpp"
#include "reach/study/sweep.hpp"
#include "study_from_store.hpp"

namespace reach::app {
namespace {

struct ExperimentArgs {
  int subjects = 10;
  std::uint64_t seed = 1;
  std::string out;
  bool json = false, quiet = false;
  int jobs = 2;
  double window_s = 1.0;
  std::string epoch_filter = "causal";
  std::string gaze_path = "axis_runs";
  std::string from_trials;  // analyse this trials.csv instead of simulating
  std::string from_db;      // analyse the trials stored in this database instead of simulating
  std::string sweep;        // PARAM=V1,V2,...: the study at each value of a cohort parameter
};

// The analysis alone, on a table of trials recorded anywhere (real people's sessions).
int analyse_file(const ExperimentArgs& a) {
  const auto t0 = std::chrono::steady_clock::now();
  std::ifstream f(a.from_trials);
  if (!f) throw InvalidArgument("--from-trials", "'" + a.from_trials + "'", "a readable trials.csv");
  study::ReportInputs in;
  in.provenance = "Trials read from " + a.from_trials + " (`reach experiment --from-trials`).";
  in.trials = study::read_trials_csv(f);
  const study::Analysis analysis = study::analyse(in.trials);
  if (!a.out.empty()) study::write_report(a.out, in, analysis);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cout << study::summary_json(analysis, wall).dump() << "\n";
  return 0;
}

// The analysis of what a server stored: real people's sessions, or experiments it ran. The file
// is opened read-only, so a running server may keep using it.
int analyse_store(const ExperimentArgs& a) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto store = db::Store::open_read_only(a.from_db);
  study::ReportInputs in = report_inputs_from_store(*store);
  const std::string where = db::redacted_target(a.from_db);  // a URL's password stays out of reports
  if (in.trials.empty()) throw DataError("no_trials", where + " holds no ended trial to analyse");
  in.provenance = "Trials read from the database " + where + " (`reach experiment --from-db`).";
  const study::Analysis analysis = study::analyse(in.trials);
  if (!a.out.empty()) study::write_report(a.out, in, analysis);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cout << study::summary_json(analysis, wall).dump() << "\n";
  return 0;
}

// The study the options describe (subjects, seed, threads, decoder window, epochs, gaze).
study::StudyConfig study_config(const ExperimentArgs& a) {
  study::StudyConfig cfg;
  cfg.subjects = a.subjects;
  cfg.seed = a.seed;
  cfg.jobs = a.jobs;
  cfg.window_s = a.window_s;
  cfg.epoch_filter = a.epoch_filter;
  cfg.gaze_path = eeg::gaze_path_from_string(a.gaze_path);
  return cfg;
}

// The study at each value of one parameter of the virtual cohort, then sweep.md and its figures.
int run_sweep(const ExperimentArgs& a) {
  const auto t0 = std::chrono::steady_clock::now();
  study::SweepConfig sc = study::parse_sweep(a.sweep, study_config(a));
  if (!a.quiet && isatty(STDERR_FILENO))
    sc.progress = [t0](int done, int total) {
      const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::fprintf(stderr, "\rsweep %d/%d points  %.0f s", done, total, el);
      if (done == total) std::fprintf(stderr, "\n");
      std::fflush(stderr);
    };
  const study::SweepResult r = study::run_sweep(sc);
  if (!a.out.empty()) study::write_sweep_report(a.out, r);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const nlohmann::json j = study::sweep_json(r, wall);
  if (a.json) {
    std::cout << j.dump() << "\n";
    return 0;
  }
  std::printf("%-10s %8s %11s %22s %22s\n", sc.parameter.substr(0, 10).c_str(), "CCA", "brightness",
              "single time P/DAV/DV", "deceleration");
  for (const auto& p : r.points) {
    const auto& m = p.analysis.metric("single_reaching_time_s").mean;
    std::printf("%-10.3g %7.1f%% %10.1f%% %8.2f/%5.2f/%5.2f %21.1f%%\n", p.value, 100 * p.cca_accuracy,
                100 * p.brightness_accuracy, m[0], m[1], m[2], 100 * p.analysis.metric("deceleration_success").mean[0]);
  }
  std::printf("wall %.1f s%s\n", wall, a.out.empty() ? "" : (", report in " + a.out + "/sweep.md").c_str());
  return 0;
}

int run(const ExperimentArgs& a) {
  if (!a.sweep.empty() && (!a.from_trials.empty() || !a.from_db.empty()))
    throw UsageError("--sweep", "'" + a.sweep + "' with --from-trials or --from-db", "a sweep simulates its own trials");
  if (!a.sweep.empty()) return run_sweep(a);
  if (!a.from_trials.empty() && !a.from_db.empty())
    throw InvalidArgument("--from-db", "'" + a.from_db + "' with --from-trials", "one source of trials");
  if (!a.from_trials.empty()) return analyse_file(a);
  if (!a.from_db.empty()) return analyse_store(a);
  const auto t0 = std::chrono::steady_clock::now();
  study::StudyConfig cfg = study_config(a);
  cfg.keep_steps = !a.out.empty();
  cfg.validate();
  const bool tty = isatty(STDERR_FILENO) && !a.quiet;
  if (tty)
    cfg.progress = [t0](int done, int total) {
      const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const int width = 30, filled = total ? done * width / total : 0;
      std::fprintf(stderr, "\rexperiment [%s%s] %d/%d sessions  %.0f s", std::string(filled, '#').c_str(),
                   std::string(width - filled, '.').c_str(), done, total, el);
      std::fflush(stderr);
    };
  const study::StudyResult result = study::run_study(cfg);
  if (tty) std::fprintf(stderr, "\n");

  study::ReportInputs in;
  in.provenance = "Virtual cohort: subjects 1–" + std::to_string(a.subjects) + " of the default cohort, seed " +
                  std::to_string(a.seed) + ", decoder window " + study::number(a.window_s) +
                  " s, " + a.epoch_filter + " calibration epochs, gaze path " + a.gaze_path + "; simulated clocks and the simulated UR5 (`reach experiment`). Simulated experiment time " +
                  std::to_string(static_cast<long long>(result.experiment_time_s() / 60.0 + 0.5)) + " min.";
  in.subjects = result.all_subjects();
  in.trials = result.all_trials();
  in.steps = result.all_steps();
  if (!result.subjects.empty()) {
    in.features_subject = result.subjects.front().info.subject;
    in.features_high = result.subjects.front().features_high;
    in.features_low = result.subjects.front().features_low;
  }
  const study::Analysis analysis = study::analyse(in.trials);
  if (!a.out.empty()) study::write_report(a.out, in, analysis);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (a.json) {
    std::cout << study::summary_json(analysis, wall).dump() << "\n";
    return 0;
  }
  std::printf("%-26s %10s %10s %10s   ANOVA\n", "metric (mean over subjects)", "proposed", "dav", "dv");
  for (const auto& m : analysis.metrics) {
    std::printf("%-26s %10.3f %10.3f %10.3f", m.key.c_str(), m.mean[0], m.mean[1], m.mean[2]);
    if (m.anova) std::printf("   F=%.2f p=%.4g%s", m.anova->F, m.anova->p_reported(), m.anova->gg_applied ? " (GG)" : "");
    std::printf("\n");
  }
  std::printf("subjects %d, trials %d, simulated %.0f min, wall %.1f s%s\n", a.subjects, analysis.n_trials,
              result.experiment_time_s() / 60.0, wall, a.out.empty() ? "" : (", report in " + a.out + "/report.md").c_str());
  return 0;
}

}  // namespace

Runner add_experiment_command(CLI::App& app) {
  auto args = std::make_shared<ExperimentArgs>();
  CLI::App* cmd = app.add_subcommand("experiment", "Run the paper's experiment on the virtual cohort and analyse it");
  cmd->add_option("--subjects", args->subjects, "Virtual subjects 1..N")->capture_default_str();
  cmd->add_option("--seed", args->seed, "Seed of orders, targets and EEG noise")->capture_default_str();
  cmd->add_option("--out", args->out, "Directory for report.md, CSVs and figures (none: print only)");
  cmd->add_option("--jobs", args->jobs, "Worker threads (results do not depend on it)")->capture_default_str();
  cmd->add_option("--window", args->window_s, "Decoder window d, seconds (0.5-4)")->capture_default_str();
  cmd->add_option("--epoch-filter", args->epoch_filter,
                  "Calibration epochs filtered causal (as online) or zero_phase (method.md section 3)")
      ->check(CLI::IsMember({"causal", "zero_phase"}))
      ->capture_default_str();
  cmd->add_option("--gaze-path", args->gaze_path,
                  "How the virtual subjects look for the target: axis_runs (along one axis until it is within "
                  "the hit radius / sqrt 2, then the other, as the paper's subjects) or larger_error (the axis "
                  "with the larger error at every step)")
      ->check(CLI::IsMember({"axis_runs", "larger_error"}))
      ->capture_default_str();
  cmd->add_option("--from-trials", args->from_trials,
                  "Analyse this trials.csv (any source, e.g. recorded sessions) instead of simulating; prints the JSON summary");
  cmd->add_option("--from-db", args->from_db,
                  "Analyse the trials stored in this reach database, an SQLite file or a postgresql:// URL (real "
                  "sessions, stored experiments; opened read-only) instead of simulating; prints the JSON summary");
  cmd->add_option("--sweep", args->sweep,
                  "PARAM=V1,V2,...: run the study at each value of one cohort parameter (brightness_ratio, "
                  "ssvep_uv, ssvep_modulation) with the same seeds and targets; --out gets sweep.md and its figures");
  cmd->add_flag("--json", args->json, "Print the summary as one JSON object");
  cmd->add_flag("--quiet", args->quiet, "No progress bar");
  return [args] { return run(*args); };
}

}  // namespace reach::app
