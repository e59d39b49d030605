// `reach calibrate`: the offline calibration protocol against the virtual subject (run as fast
// as the CPU allows), or a kept recording, then training.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <unistd.h>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "reach/calib/protocol.hpp"
#include "reach/core/errors.hpp"
#include "reach/eeg/virtual_subject.hpp"

namespace reach::app {
namespace {

struct CalibrateArgs {
  std::string source = "virtual";
  std::uint64_t subject_seed = 1;
  std::uint64_t protocol_seed = 1;
  double window_s = 1.0;
  std::string epoch_filter = "causal";
  std::string model_out, recording, recording_out;
  bool json = false, quiet = false;
};

calib::CalibrationRecording record_virtual(const CalibrateArgs& a) {
  if (a.source != "virtual") throw InvalidArgument("--source", "'" + a.source + "'", "virtual");
  calib::ProtocolParams protocol;
  protocol.seed = a.protocol_seed;
  const auto schedule = calib::calibration_schedule(protocol);
  eeg::SimulatedClock clock;
  eeg::VirtualSubject subject(eeg::VirtualSubjectConfig::for_subject(a.subject_seed),
                              std::make_shared<eeg::ScriptedGaze>(calib::gaze_schedule(schedule)), clock);
  const bool tty = !a.quiet && isatty(STDERR_FILENO);
  auto progress = [&](const calib::ProgressEvent& e) {
    if (a.quiet || (e.phase != calib::Phase::flicker && e.phase != calib::Phase::done)) return;
    const int done = e.phase == calib::Phase::done ? e.n_blocks * e.n_trials_per_block
                                                   : e.block * e.n_trials_per_block + e.trial;
    const int block = e.phase == calib::Phase::done ? e.n_blocks : e.block + 1;
    std::cerr << (tty ? "\r" : "") << "calibrate: block " << block << "/" << e.n_blocks << ", trial "
              << done << "/" << e.n_blocks * e.n_trials_per_block << (tty ? "" : "\n") << std::flush;
    if (tty && e.phase == calib::Phase::done) std::cerr << "\n";
  };
  return calib::record_calibration(subject, clock, protocol, progress);
}

// The files a run reads or writes, each with the option that names it. Two that land on one
// path would overwrite each other (a model written over the recording it came with), so the run
// is refused before anything is done.
void refuse_clashing_paths(const CalibrateArgs& a) {
  namespace fs = std::filesystem;
  std::vector<std::pair<std::string, fs::path>> files;
  if (!a.model_out.empty()) files.emplace_back("--model-out", a.model_out);
  if (!a.recording_out.empty()) {
    files.emplace_back("--recording-out", a.recording_out + ".json");
    files.emplace_back("--recording-out", a.recording_out + ".f32");
  }
  if (!a.recording.empty()) files.emplace_back("--recording", a.recording);
  for (std::size_t i = 0; i < files.size(); ++i)
    for (std::size_t j = i + 1; j < files.size(); ++j) {
      std::error_code ec1, ec2;
      const fs::path p = fs::weakly_canonical(files[i].second, ec1), q = fs::weakly_canonical(files[j].second, ec2);
      const bool same = (ec1 || ec2) ? files[i].second.lexically_normal() == files[j].second.lexically_normal() : p == q;
      if (same && files[i].first != files[j].first)
        throw Error("cli.usage", files[i].first + " and " + files[j].first + " would both use " +
                                     files[j].second.string() + "; give them different paths" +
                                     (a.recording_out.empty() ? std::string()
                                                              : " (e.g. --model-out " + a.recording_out + "-model.json)"));
    }
}

int run(const CalibrateArgs& a) {
  refuse_clashing_paths(a);
  const calib::CalibrationRecording rec = a.recording.empty() ? record_virtual(a) : calib::load_recording(a.recording);
  if (!a.recording_out.empty()) calib::save_recording(rec, a.recording_out);
  calib::TrainParams tp;
  tp.features.window_s = a.window_s;
  tp.features.epoch_filter = core::epoch_filter_from_string(a.epoch_filter);
  const calib::TrainResult r = calib::train_from_recording(rec, tp);
  if (!a.model_out.empty()) {
    std::ofstream out(a.model_out);
    out << calib::model_to_json(r.model).dump(2) << "\n";
    if (!out) throw DataError("write_failed", "cannot write the model to " + a.model_out);
  }
  nlohmann::json report = calib::report_to_json(r.report);
  report["subject_seed"] = a.subject_seed;
  report["source"] = a.recording.empty() ? a.source : "recording:" + a.recording;
  if (a.json) {
    std::cout << report.dump() << "\n";
    return 0;
  }
  const auto& rep = r.report;
  std::cout << std::fixed << std::setprecision(1)
            << (a.recording.empty() ? "virtual subject " + std::to_string(a.subject_seed) : "recording " + a.recording)
            << ", window "
            << a.window_s << " s, " << a.epoch_filter << " epoch filter, " << rec.trials.size() << " trials\n"
            << "4-class CCA accuracy   " << 100 * rep.cca_accuracy << " % of " << rep.n_windows << " windows\n"
            << "brightness accuracy    " << 100 * rep.brightness_accuracy << " % (K = " << rep.n_components
            << ", sigma = " << std::setprecision(2) << rep.sigma << ")\n"
            << "d_m " << rep.d_m << ", v_cons " << rep.v_cons_px_s << " px/s\n";
  return 0;
}

}  // namespace

Runner add_calibrate_command(CLI::App& app) {
  auto args = std::make_shared<CalibrateArgs>();
  CLI::App* cmd = app.add_subcommand(
      "calibrate", "Run the calibration protocol (4 blocks x 8 trials, 2 s cue, 7 s flicker) and train a model");
  cmd->add_option("--source", args->source, "EEG source: virtual (the virtual subject)")->capture_default_str();
  cmd->add_option("--subject-seed", args->subject_seed, "Virtual subject of the cohort")->capture_default_str();
  cmd->add_option("--protocol-seed", args->protocol_seed, "Seed of the trial order")->capture_default_str();
  cmd->add_option("--window", args->window_s, "Window length d, seconds (0.5-4)")->capture_default_str();
  cmd->add_option("--epoch-filter", args->epoch_filter,
                  "How training epochs are filtered: causal (as the online decoder, warmed up on the cue) or "
                  "zero_phase (method.md section 3)")
      ->check(CLI::IsMember({"causal", "zero_phase"}))
      ->capture_default_str();
  cmd->add_option("--model-out", args->model_out, "Write the trained model (JSON) to this file");
  cmd->add_option("--recording-out", args->recording_out,
                  "Keep the raw calibration recording as PATH.f32 + PATH.json (retrain later with --recording)");
  cmd->add_option("--recording", args->recording,
                  "Train from a kept calibration recording (PATH.json) instead of running the protocol");
  cmd->add_flag("--json", args->json, "Print the report as one JSON object");
  cmd->add_flag("--quiet", args->quiet, "No progress on stderr");
  return [args] { return run(*args); };
}

}  // namespace reach::app
