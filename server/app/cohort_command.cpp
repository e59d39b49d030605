// `reach cohort`: the calibration protocol on each virtual subject of the default cohort, the
// check that the cohort behaves like the paper's subjects offline (4-class CCA 90.5 %,
// brightness 69.1 %).
#include <atomic>
#include <iomanip>
#include <iostream>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "reach/calib/protocol.hpp"
#include "reach/core/errors.hpp"
#include "reach/eeg/virtual_subject.hpp"

namespace reach::app {
namespace {

struct CohortArgs {
  int subjects = 10;
  double window_s = 1.0;
  int threads = 0;
  bool json = false, quiet = false;
};

struct SubjectOutcome {
  std::uint64_t seed = 0;
  double cca = 0, brightness = 0;
};

SubjectOutcome calibrate_subject(std::uint64_t seed, double window_s) {
  calib::ProtocolParams protocol;
  protocol.seed = seed;  // each subject its own trial order
  const auto schedule = calib::calibration_schedule(protocol);
  eeg::SimulatedClock clock;
  eeg::VirtualSubject subject(eeg::VirtualSubjectConfig::for_subject(seed),
                              std::make_shared<eeg::ScriptedGaze>(calib::gaze_schedule(schedule)), clock);
  const calib::CalibrationRecording rec = calib::record_calibration(subject, clock, protocol);
  calib::TrainParams tp;
  tp.features.window_s = window_s;
  const calib::TrainResult r = calib::train_from_recording(rec, tp);
  return {seed, r.report.cca_accuracy, r.report.brightness_accuracy};
}

int run(const CohortArgs& a) {
  require_within("--subjects", a.subjects, 1, 1000);
  std::vector<SubjectOutcome> out(static_cast<std::size_t>(a.subjects));
  std::vector<std::exception_ptr> errors(out.size());
  std::atomic<std::size_t> next{0};
  std::atomic<int> done{0};
  std::mutex io;
  auto worker = [&] {
    for (std::size_t i; (i = next.fetch_add(1)) < out.size();) {
      try {
        out[i] = calibrate_subject(i + 1, a.window_s);
      } catch (...) {
        errors[i] = std::current_exception();
      }
      const int d = ++done;
      if (!a.quiet) {
        std::lock_guard lock(io);
        std::cerr << "cohort: " << d << "/" << out.size() << " subjects\n";
      }
    }
  };
  const unsigned n = std::clamp<unsigned>(a.threads > 0 ? static_cast<unsigned>(a.threads)
                                                        : std::max(1u, std::thread::hardware_concurrency()),
                                          1u, static_cast<unsigned>(out.size()));
  {
    std::vector<std::jthread> pool;
    for (unsigned t = 1; t < n; ++t) pool.emplace_back(worker);
    worker();
  }
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
  double mean_cca = 0, mean_b = 0;
  for (const auto& s : out) mean_cca += s.cca / out.size(), mean_b += s.brightness / out.size();
  if (a.json) {
    nlohmann::json j = {{"subjects", nlohmann::json::array()}, {"mean_cca_accuracy", mean_cca},
                        {"mean_brightness_accuracy", mean_b}, {"window_s", a.window_s}};
    for (const auto& s : out)
      j["subjects"].push_back({{"subject_seed", s.seed}, {"cca_accuracy", s.cca}, {"brightness_accuracy", s.brightness}});
    std::cout << j.dump() << "\n";
    return 0;
  }
  std::cout << "subject  CCA (4 classes)  brightness\n" << std::fixed << std::setprecision(1);
  for (const auto& s : out)
    std::cout << std::setw(7) << s.seed << std::setw(15) << 100 * s.cca << " %" << std::setw(10) << 100 * s.brightness
              << " %\n";
  std::cout << "   mean" << std::setw(15) << 100 * mean_cca << " %" << std::setw(10) << 100 * mean_b
            << " %   (paper: 90.5 %, 69.1 %)\n";
  return 0;
}

}  // namespace

Runner add_cohort_command(CLI::App& app) {
  auto args = std::make_shared<CohortArgs>();
  CLI::App* cmd = app.add_subcommand("cohort", "Calibrate every virtual subject of the cohort and print the accuracies");
  cmd->add_option("--subjects", args->subjects, "Subjects 1..N of the cohort")->capture_default_str();
  cmd->add_option("--window", args->window_s, "Window length d, seconds (0.5-4)")->capture_default_str();
  cmd->add_option("--threads", args->threads, "Worker threads (default: one per core)");
  cmd->add_flag("--json", args->json, "Print one JSON object");
  cmd->add_flag("--quiet", args->quiet, "No progress on stderr");
  return [args] { return run(*args); };
}

}  // namespace reach::app
