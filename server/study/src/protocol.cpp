#include "reach/study/protocol.hpp"

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <exception>
#include <mutex>
#include <thread>

#include "reach/calib/protocol.hpp"
#include "reach/calib/train.hpp"
#include "reach/core/brightness.hpp"
#include "reach/core/errors.hpp"
#include "reach/core/gmm.hpp"
#include "reach/eeg/virtual_subject.hpp"
#include "reach/sim/sim_arm.hpp"
#include "reach/task/session.hpp"

namespace reach::study {
namespace {

// A seed for one purpose of one subject: SplitMix64 over (study seed, subject, tag).
std::uint64_t derive(std::uint64_t seed, int subject_index, std::uint64_t tag) {
  core::PortableRng rng(seed * 0x9E3779B97F4A7C15ull ^ (static_cast<std::uint64_t>(subject_index) << 20) ^ (tag << 8));
  rng.next_u64();
  return rng.next_u64();
}

enum Tag : std::uint64_t { kCalibOrder = 1, kCalibNoise = 2, kSingleTargets = 3, kMultiTargets = 4, kSession = 16 };

int method_idx(core::ControlMethod m) {
  return m == core::ControlMethod::proposed ? 0 : m == core::ControlMethod::dav ? 1 : 2;
}

struct Collector : task::SessionObserver {
  std::string subject, method, kind;
  int order = 0;
  bool keep_steps = true;
  std::vector<TrialRow>* trials = nullptr;
  std::vector<StepRow>* steps = nullptr;
  void on_step(const core::Step& s) override {
    if (keep_steps) steps->push_back(step_row(subject, method, kind, s));
  }
  void on_trial_ended(const task::TrialInfo& i, const task::TrialMetrics& m) override {
    trials->push_back(trial_row(subject, order, i, m));
  }
};

}  // namespace

void StudyConfig::validate() const {
  require_within("subjects", subjects, 1, 1000);
  require_within("jobs", jobs, 1, 256);
  require_within("window_s", window_s, 0.5, 4.0);
  require_within("single_targets", single_targets, 1, 100);
  require_within("multi_trials", multi_trials, 1, 100);
  core::epoch_filter_from_string(epoch_filter);  // throws InvalidArgument naming it
}

std::array<core::ControlMethod, 3> method_order(std::uint64_t seed, int subject_index) {
  using M = core::ControlMethod;
  // Rows of the two 3×3 Latin squares of a Williams design: every method in every position
  // and after every other method equally often over six subjects.
  std::array<std::array<M, 3>, 6> orders{{{M::proposed, M::dav, M::dv},
                                          {M::dav, M::dv, M::proposed},
                                          {M::dv, M::proposed, M::dav},
                                          {M::dv, M::dav, M::proposed},
                                          {M::proposed, M::dv, M::dav},
                                          {M::dav, M::proposed, M::dv}}};
  core::PortableRng rng(seed ^ 0x0DE7C0DEull);
  for (std::size_t i = orders.size() - 1; i > 0; --i) std::swap(orders[i], orders[rng.below(i + 1)]);
  return orders[static_cast<std::size_t>(subject_index % 6)];
}

std::string subject_label(int index) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "S%02d", index + 1);
  return buf;
}

SubjectData run_subject(const StudyConfig& config, int index) {
  const std::uint64_t subject_seed = static_cast<std::uint64_t>(index) + 1;  // the cohort's subject
  const std::string label = subject_label(index);
  SubjectData out;
  out.info.subject = label;
  out.info.subject_seed = subject_seed;

  // Calibration on its own simulated clock, then training.
  calib::ProtocolParams protocol;
  protocol.seed = derive(config.seed, index, kCalibOrder);
  eeg::SimulatedClock calib_clock;
  auto calib_cfg = eeg::VirtualSubjectConfig::for_subject(subject_seed, config.cohort);
  calib_cfg.noise_seed = derive(config.seed, index, kCalibNoise);
  eeg::VirtualSubject calib_subject(
      calib_cfg, std::make_shared<eeg::ScriptedGaze>(calib::gaze_schedule(calib::calibration_schedule(protocol))),
      calib_clock);
  const calib::CalibrationRecording rec = calib::record_calibration(calib_subject, calib_clock, protocol);
  out.experiment_time_s += calib_clock.now_s();
  calib::TrainParams tp;
  tp.features.window_s = config.window_s;
  tp.features.epoch_filter = core::epoch_filter_from_string(config.epoch_filter);
  tp.created_utc = "1970-01-01T00:00:00Z";  // fixed: the result must not depend on the date
  const calib::TrainResult trained = calib::train_from_recording(rec, tp);
  const calib::CalibrationModel& model = trained.model;
  out.info.cca_accuracy = trained.report.cca_accuracy;
  out.info.brightness_accuracy = trained.report.brightness_accuracy;
  out.info.n_components = trained.report.n_components;
  out.info.sigma = trained.report.sigma;
  out.info.d_m = trained.report.d_m;
  out.info.v_cons_px_s = trained.report.v_cons_px_s;
  out.features_high = trained.report.features_high;
  out.features_low = trained.report.features_low;
  if (out.features_high.rows() > 0) out.calib_d_high = model.brightness.posterior_difference(out.features_high);
  if (out.features_low.rows() > 0) out.calib_d_low = model.brightness.posterior_difference(out.features_low);
  out.info.n_high = static_cast<int>(out.features_high.rows());
  out.info.n_low = static_cast<int>(out.features_low.rows());
  if (config.progress) config.progress(1, 0);  // the runner counts; (1, 0) = "one more session"

  const auto order = method_order(config.seed, index);
  for (std::size_t i = 0; i < order.size(); ++i)
    out.info.method_order += std::string(i ? "," : "") + task::to_string(order[i]);

  // The same targets for the three methods of a task.
  task::TaskParams single_task, multi_task;
  single_task.kind = task::TaskKind::single;
  multi_task.kind = task::TaskKind::multi;
  const auto single_targets = task::draw_targets(single_task, config.single_targets, derive(config.seed, index, kSingleTargets));
  const auto multi_targets = task::draw_targets(multi_task, config.multi_trials, derive(config.seed, index, kMultiTargets));

  for (const task::TaskKind kind : {task::TaskKind::single, task::TaskKind::multi}) {
    for (std::size_t pos = 0; pos < order.size(); ++pos) {
      const core::ControlMethod method = order[pos];
      task::SessionConfig cfg;
      cfg.method = method;
      cfg.task = kind == task::TaskKind::single ? single_task : multi_task;
      cfg.trials = kind == task::TaskKind::single ? single_targets : multi_targets;
      const std::uint64_t session_tag = kSession + 3 * (kind == task::TaskKind::single ? 0 : 1) + method_idx(method);
      cfg.seed = derive(config.seed, index, session_tag + 100);
      auto clock = std::make_shared<eeg::SimulatedClock>();
      auto vcfg = eeg::VirtualSubjectConfig::for_subject(subject_seed, config.cohort);
      vcfg.noise_seed = derive(config.seed, index, session_tag);
      task::SessionParts parts;
      parts.clock = clock;
      parts.task_gaze =
          std::make_shared<eeg::TaskGaze>(task::task_gaze_params(vcfg.subject, method, config.gaze_path, cfg.task));
      parts.source = std::make_unique<eeg::VirtualSubject>(vcfg, parts.task_gaze, *clock);
      parts.arm = std::make_unique<sim::SimArm>();
      parts.model = model;
      Collector obs;
      obs.subject = label;
      obs.method = task::to_string(method);
      obs.kind = task::to_string(kind);
      obs.order = static_cast<int>(pos);
      obs.keep_steps = config.keep_steps;
      obs.trials = &out.trials;
      obs.steps = &out.steps;
      task::SessionRunner runner(cfg, std::move(parts), obs);
      runner.run();
      if (runner.state() != task::SessionState::finished)
        throw Error("study.session", label + " " + obs.method + " " + obs.kind + ": the session ended " +
                                         task::to_string(runner.state()));
      out.experiment_time_s += clock->now_s();
      if (config.progress) config.progress(1, 0);
    }
  }
  return out;
}

StudyResult run_study(const StudyConfig& config) {
  config.validate();
  StudyResult result;
  result.config = config;
  result.subjects.resize(static_cast<std::size_t>(config.subjects));
  std::vector<std::exception_ptr> errors(result.subjects.size());
  const int total = config.subjects * 7;
  std::mutex progress_mu;
  int done = 0;
  StudyConfig worker_cfg = config;
  worker_cfg.progress = [&](int, int) {
    std::lock_guard lock(progress_mu);
    ++done;
    if (config.progress) config.progress(done, total);
  };
  std::atomic<int> next{0};
  auto worker = [&] {
    for (int i; (i = next.fetch_add(1)) < config.subjects;) {
      try {
        result.subjects[static_cast<std::size_t>(i)] = run_subject(worker_cfg, i);
      } catch (...) {
        errors[static_cast<std::size_t>(i)] = std::current_exception();
      }
    }
  };
  const int n_threads = std::min(config.jobs, config.subjects);
  {
    std::vector<std::jthread> pool;
    for (int t = 1; t < n_threads; ++t) pool.emplace_back(worker);
    worker();
  }
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
  return result;
}

std::vector<TrialRow> StudyResult::all_trials() const {
  std::vector<TrialRow> out;
  for (const auto& s : subjects) out.insert(out.end(), s.trials.begin(), s.trials.end());
  return out;
}
std::vector<StepRow> StudyResult::all_steps() const {
  std::vector<StepRow> out;
  for (const auto& s : subjects) out.insert(out.end(), s.steps.begin(), s.steps.end());
  return out;
}
std::vector<SubjectRow> StudyResult::all_subjects() const {
  std::vector<SubjectRow> out;
  for (const auto& s : subjects) out.push_back(s.info);
  return out;
}
double StudyResult::experiment_time_s() const {
  double t = 0;
  for (const auto& s : subjects) t += s.experiment_time_s;
  return t;
}

}  // namespace reach::study
