// Whole online sessions: a model trained on a virtual subject's calibration, the same subject
// following the task through TaskGaze, the simulated UR5, the loop on a SimulatedClock (and
// once on a SteadyClock). Real measurements: the figures printed here are the ones reported.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <mutex>
#include <numeric>
#include <thread>

#include <gtest/gtest.h>

#include "reach/calib/protocol.hpp"
#include "reach/core/step.hpp"
#include "reach/eeg/virtual_subject.hpp"
#include "reach/sim/sim_arm.hpp"
#include "reach/task/session.hpp"

namespace {

using namespace reach;
using namespace reach::task;

constexpr std::uint64_t kSubject = 1;

// Polls done() in wall time until it holds or the deadline passes; says whether it held.
bool wait_until(const std::function<bool()>& done, std::chrono::steady_clock::time_point deadline,
                std::chrono::microseconds poll = std::chrono::microseconds(100)) {
  while (!done()) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(poll);
  }
  return true;
}

// One single-target trial far from the centre (the arm is moving there), one attempt.
SessionConfig one_far_trial(double timeout_s) {
  SessionConfig cfg;
  cfg.trials = {{{900.0, 120.0}}};
  cfg.task.max_attempts = 1;
  cfg.task.single_timeout_s = timeout_s;
  return cfg;
}

// Calibration (4 blocks × 8 trials on a SimulatedClock) and training, 1 s windows; once per
// test process.
calib::CalibrationModel trained_model() {
  static std::optional<calib::CalibrationModel> cached;
  if (cached) return *cached;
  const auto t0 = std::chrono::steady_clock::now();
  calib::ProtocolParams protocol;
  const auto schedule = calib::calibration_schedule(protocol);
  eeg::SimulatedClock clock;
  eeg::VirtualSubject subject(eeg::VirtualSubjectConfig::for_subject(kSubject),
                              std::make_shared<eeg::ScriptedGaze>(calib::gaze_schedule(schedule)), clock);
  const auto rec = calib::record_calibration(subject, clock, protocol);
  calib::TrainParams tp;
  tp.features.window_s = 1.0;
  tp.created_utc = "2026-01-01T00:00:00Z";
  cached = calib::train_from_recording(rec, tp).model;
  std::printf("calibration + training: %.2f s wall\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return *cached;
}

struct Recorder : SessionObserver {
  std::mutex mu;
  std::vector<std::pair<SessionState, std::string>> states;
  std::vector<core::Step> steps;
  std::vector<std::pair<TrialInfo, TrialMetrics>> trials;
  std::vector<TrialInfo> started;
  std::vector<Alert> alerts;
  std::vector<sim::ArmState> arm;
  std::vector<double> step_wall_s;  // steady_clock at each on_step
  std::vector<double> trial_end_clock_s;  // clock time at each on_trial_ended
  std::vector<double> state_clock_s;      // clock time at each on_state_change
  const eeg::Clock* clock = nullptr;
  int frames = 0;
  bool keep_arm = false;

  void on_state_change(SessionState s, const std::string& r) override {
    std::lock_guard l(mu);
    states.emplace_back(s, r);
    state_clock_s.push_back(clock ? clock->now_s() : NAN);  // on the loop thread, at the tick of the change
  }
  void on_frame(const StateFrame&) override { ++frames; }
  void on_step(const core::Step& s) override {
    std::lock_guard l(mu);
    steps.push_back(s);
    step_wall_s.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count());
  }
  void on_arm(const sim::ArmState& s) override {
    if (keep_arm) arm.push_back(s);
  }
  void on_trial_started(const TrialInfo& i) override { started.push_back(i); }
  void on_trial_ended(const TrialInfo& i, const TrialMetrics& m) override {
    std::lock_guard l(mu);
    trials.emplace_back(i, m);
    if (clock) trial_end_clock_s.push_back(clock->now_s());
  }
  void on_alert(const Alert& a) override {
    std::lock_guard l(mu);
    alerts.push_back(a);
  }
  int count_alerts(const std::string& kind) const {
    return static_cast<int>(std::count_if(alerts.begin(), alerts.end(), [&](const Alert& a) { return a.kind == kind; }));
  }
  bool went_through(SessionState s) const {
    return std::any_of(states.begin(), states.end(), [&](const auto& p) { return p.first == s; });
  }
};

// A source wrapper that misbehaves on a clock schedule.
class FaultySource : public eeg::Source {
public:
  enum class Mode { silent, nan, throws };
  FaultySource(std::unique_ptr<eeg::Source> inner, const eeg::Clock& clock, Mode mode, double from_s, double to_s)
      : inner_(std::move(inner)), clock_(clock), mode_(mode), from_(from_s), to_(to_s) {}
  const eeg::SourceInfo& info() const override { return inner_->info(); }
  bool finished() const override { return false; }
  std::optional<eeg::Chunk> read(std::int64_t max_samples) override {
    const double now = clock_.now_s();
    const bool faulty = now >= from_ && now < to_;
    if (faulty && mode_ == Mode::silent) return std::nullopt;  // the backlog comes after
    if (faulty && mode_ == Mode::throws) throw std::runtime_error("amplifier unplugged");
    auto c = inner_->read(max_samples);
    if (c && faulty && mode_ == Mode::nan) c->data.setConstant(std::numeric_limits<float>::quiet_NaN());
    if (c && now < from_) last_before_fault_s = now;
    return c;
  }
  double last_before_fault_s = 0.0;  // clock time of the last chunk handed out before the fault

private:
  std::unique_ptr<eeg::Source> inner_;
  const eeg::Clock& clock_;
  Mode mode_;
  double from_, to_;
};

struct Built {
  std::shared_ptr<eeg::Clock> clock;
  FaultySource* faulty = nullptr;
  sim::SimArm* arm = nullptr;  // owned by the runner; read only when its loop is not running
  std::unique_ptr<SessionRunner> runner;
};

Built build(const SessionConfig& cfg, Recorder& rec, std::shared_ptr<eeg::Clock> clock = nullptr,
            std::optional<FaultySource::Mode> fault = std::nullopt, double from_s = 0, double to_s = 0) {
  Built b;
  b.clock = clock ? clock : std::make_shared<eeg::SimulatedClock>();
  rec.clock = b.clock.get();
  const auto vcfg = eeg::VirtualSubjectConfig::for_subject(kSubject);
  SessionParts parts;
  parts.clock = b.clock;
  parts.task_gaze = std::make_shared<eeg::TaskGaze>(eeg::TaskGaze::from(vcfg.subject));
  std::unique_ptr<eeg::Source> src = std::make_unique<eeg::VirtualSubject>(vcfg, parts.task_gaze, *b.clock);
  if (fault) {
    auto f = std::make_unique<FaultySource>(std::move(src), *b.clock, *fault, from_s, to_s);
    b.faulty = f.get();
    src = std::move(f);
  }
  parts.source = std::move(src);
  auto arm = std::make_unique<sim::SimArm>();
  b.arm = arm.get();
  parts.arm = std::move(arm);
  parts.model = trained_model();
  b.runner = std::make_unique<SessionRunner>(cfg, std::move(parts), rec);
  return b;
}

double mean(const std::vector<double>& v) {
  return v.empty() ? NAN : std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

TEST(TaskSession, SingleTarget_ThreeMethods_MostTrialsHitWithPlausibleTimes) {
  const calib::CalibrationModel model = trained_model();
  std::printf("model: K=%d sigma=%.2f v_cons=%.2f px/s brightness acc %.3f\n", model.n_components, model.sigma,
              model.v_cons_px_s, model.brightness_accuracy);
  for (const auto method : {core::ControlMethod::proposed, core::ControlMethod::dav, core::ControlMethod::dv}) {
    SessionConfig cfg;
    cfg.method = method;
    cfg.seed = 11;  // the same 8 targets for every method
    Recorder rec;
    const auto t0 = std::chrono::steady_clock::now();
    Built b = build(cfg, rec);
    b.runner->run();
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_EQ(b.runner->state(), SessionState::finished) << rec.states.back().second;
    // Each of the 8 targets ends with a hit or its last failed attempt.
    int hits = 0, first_try_hits = 0, decel = 0, n_decel = 0;
    std::vector<double> times, final_d, last4, te_mean;
    for (const auto& [info, m] : rec.trials) {
      ASSERT_NE(m.status, "aborted");
      if (m.status == "hit") {
        ++hits;
        if (info.attempt == 0) ++first_try_hits;
        times.push_back(*m.reaching_time_s);
        EXPECT_LE(*m.reaching_time_s, cfg.task.single_timeout_s + 1e-9);
        EXPECT_GE(*m.reaching_time_s, 2.0);  // 4 consecutive steps on target at least
      }
      final_d.push_back(m.final_distance_px);
      last4.push_back(m.last4_distance_px);
      te_mean.push_back(m.tracking_error_mean_mm);
      if (m.deceleration_success) {
        ++n_decel;
        decel += *m.deceleration_success ? 1 : 0;
      }
      EXPECT_LT(m.tracking_error_mean_mm, 5.0);
      EXPECT_LT(m.tracking_error_final_mm, 10.0);
    }
    const int targets_done = static_cast<int>(std::count_if(rec.trials.begin(), rec.trials.end(), [&](const auto& p) {
      return p.second.status == "hit" || p.first.attempt + 1 == cfg.task.max_attempts;
    }));
    EXPECT_EQ(targets_done, 8);
    EXPECT_GE(hits, 6) << to_string(method);
    std::printf("%-8s trials %zu (hits %d, first-try %d), mean reaching %.2f s, final dist %.1f px, last4 %.1f px, "
                "decel success %d/%d, tracking %.2f mm (max of trial means %.2f), steps %zu, wall %.1f s\n",
                to_string(method), rec.trials.size(), hits, first_try_hits, mean(times), mean(final_d), mean(last4),
                decel, n_decel, mean(te_mean), *std::max_element(te_mean.begin(), te_mean.end()), rec.steps.size(), wall);
    if (method != core::ControlMethod::proposed) {
      EXPECT_EQ(decel, 0);  // constant speed = v_cons, never below
    }
    // Cursor steps of a step period at most v_h·Δt (DAV may add up to 4/3 over a turn).
    for (std::size_t i = 1; i < rec.steps.size(); ++i) {
      if (rec.steps[i].trial_index == rec.steps[i - 1].trial_index && rec.steps[i].attempt == rec.steps[i - 1].attempt) {
        ASSERT_LE((rec.steps[i].cursor_px() - rec.steps[i - 1].cursor_px()).norm(), 36.0 * 0.5 * 2 + 1e-9);
      }
    }
    EXPECT_EQ(b.runner->counts().steps, static_cast<int>(rec.steps.size()));
    EXPECT_EQ(rec.count_alerts("arm.not_settled"), 0);
    EXPECT_EQ(rec.count_alerts("arm.watchdog"), 0);
    EXPECT_EQ(rec.count_alerts("decoder.skipped"), 0);
    std::printf("         alerts: %zu (workspace.edge %d)\n", rec.alerts.size(), rec.count_alerts("workspace.edge"));
    EXPECT_GT(rec.frames, 0);
  }
}


TEST(TaskSession, MultiTarget_TargetsFollowEachOther_TheCursorStays) {
  SessionConfig cfg;
  cfg.task.kind = TaskKind::multi;
  cfg.seed = 5;
  cfg.trials = draw_targets(cfg.task, 1, cfg.seed);  // one trial of 3 targets keeps it short
  Recorder rec;
  Built b = build(cfg, rec);
  b.runner->run();
  ASSERT_EQ(b.runner->state(), SessionState::finished);
  ASSERT_EQ(rec.trials.size(), 1u);
  const auto& [info, m] = rec.trials[0];
  EXPECT_EQ(info.targets.size(), 3u);
  std::printf("multi: status %s, targets hit %d, reaching %.2f s, final dist %.1f px, tracking %.2f mm\n",
              m.status.c_str(), m.targets_hit, m.reaching_time_s.value_or(NAN), m.final_distance_px,
              m.tracking_error_mean_mm);
  EXPECT_GE(m.targets_hit, 1);
  // At every change of target the cursor goes on from where it was (no jump to the centre).
  int changes = 0;
  for (std::size_t i = 1; i < rec.steps.size(); ++i) {
    if (rec.steps[i].target_px() != rec.steps[i - 1].target_px()) {
      ++changes;
      EXPECT_EQ(rec.steps[i].target_px(), info.targets[static_cast<std::size_t>(changes)]);
      EXPECT_LE((rec.steps[i].cursor_px() - rec.steps[i - 1].cursor_px()).norm(), 36.0);
      EXPECT_LT((rec.steps[i - 1].cursor_px() - info.targets[static_cast<std::size_t>(changes - 1)]).norm(), 30.0);
    }
  }
  EXPECT_EQ(changes + (m.status == "hit" ? 1 : 0), m.targets_hit);
  // Frames at state_rate_hz of session time.
  EXPECT_NEAR(rec.frames, info.end_t_s * cfg.state_rate_hz, 3.0);
  if (m.status == "hit") {
    EXPECT_LE(*m.reaching_time_s, cfg.task.multi_timeout_s);
  }
}

TEST(TaskSession, SameSeed_FastRunsGiveIdenticalStepRecords) {
  SessionConfig cfg;
  cfg.method = core::ControlMethod::proposed;
  cfg.seed = 3;
  cfg.trials = draw_targets(cfg.task, 3, cfg.seed);
  std::vector<core::Step> runs[2];
  for (auto& out : runs) {
    Recorder rec;
    Built b = build(cfg, rec);
    b.runner->run();
    ASSERT_EQ(b.runner->state(), SessionState::finished);
    out = rec.steps;
  }
  ASSERT_EQ(runs[0].size(), runs[1].size());
  ASSERT_GT(runs[0].size(), 10u);
  for (std::size_t i = 0; i < runs[0].size(); ++i) {
    const core::Step &a = runs[0][i], &c = runs[1][i];
    SCOPED_TRACE("step " + std::to_string(i));
    EXPECT_EQ(a.trial_index, c.trial_index);
    EXPECT_EQ(a.attempt, c.attempt);
    EXPECT_EQ(a.k, c.k);
    // Every column a step has, bit for bit: the decoder, the velocity law and the arm too.
    for (const core::StepField& f : core::step_fields()) {
      if (f.integer) EXPECT_EQ(a.*f.integer, c.*f.integer) << f.name;
      else if (f.real) EXPECT_EQ(a.*f.real, c.*f.real) << f.name;
      else EXPECT_EQ(a.*f.values, c.*f.values) << f.name;
    }
  }
}

TEST(TaskSession, StopFromAnotherThread_AbortsTheTrial_ArmAtRest) {
  SessionConfig cfg;
  cfg.seed = 4;
  Recorder rec;
  Built b = build(cfg, rec);
  b.runner->start();
  // Mid-trial: wait (wall time) until the loop thread has taken a few steps of the first trial.
  wait_until([&] { return b.runner->counts().steps >= 12; }, std::chrono::steady_clock::now() + std::chrono::seconds(20),
             std::chrono::microseconds(200));
  b.runner->stop();
  b.runner->join();
  EXPECT_EQ(b.runner->state(), SessionState::stopped);
  ASSERT_FALSE(rec.trials.empty());
  EXPECT_EQ(rec.trials.back().second.status, "aborted");
  EXPECT_EQ(rec.trials.back().second.n_steps,
            static_cast<int>(std::count_if(rec.steps.begin(), rec.steps.end(), [&](const core::Step& s) {
              return s.trial_index == rec.trials.back().first.trial_index && s.attempt == rec.trials.back().first.attempt;
            })));
  EXPECT_EQ(rec.started.size(), rec.trials.size());  // every started trial was ended
  EXPECT_EQ(rec.states.back().first, SessionState::stopped);
  const SessionCounts c = b.runner->counts();
  EXPECT_EQ(c.current_trial, -1);
  // The loop stepped the arm until it was at rest before saying stopped.
  const sim::ArmState arm = b.arm->state();
  EXPECT_LT(arm.tcp_velocity_mps.norm(), 1e-4);
  EXPECT_EQ(arm.reference_velocity_mps.norm(), 0.0);
  EXPECT_FALSE(arm.flags.moving);
}

TEST(TaskSession, StalledSource_AlertsStopsTheArmPauses_ThenResumes) {
  SessionConfig cfg = one_far_trial(12.0);  // the arm is moving when the data stops
  Recorder rec;
  rec.keep_arm = true;
  const double stall_from = 6.0, stall_to = 9.0;  // clock time
  Built b = build(cfg, rec, nullptr, FaultySource::Mode::silent, stall_from, stall_to);
  b.runner->run();
  ASSERT_EQ(b.runner->state(), SessionState::finished);
  EXPECT_EQ(rec.count_alerts("eeg.stalled"), 1);
  EXPECT_EQ(rec.count_alerts("eeg.resumed"), 1);
  EXPECT_TRUE(rec.went_through(SessionState::paused));
  // The stall is detectable stall_s after the last data; from 250 ms later the arm is still.
  const double detectable = b.faulty->last_before_fault_s + cfg.stall_s;
  EXPECT_LE(b.faulty->last_before_fault_s, stall_from);
  double peak_before = 0, peak_after = 0;
  for (const auto& s : rec.arm) {
    const double v = s.tcp_velocity_mps.norm();
    if (s.t_s > stall_from - 1.0 && s.t_s < stall_from) peak_before = std::max(peak_before, v);
    if (s.t_s >= detectable + 0.25 && s.t_s < stall_to) peak_after = std::max(peak_after, v);
  }
  std::printf("stall: arm speed before %.4f m/s, from detection + 250 ms %.6f m/s\n", peak_before, peak_after);
  EXPECT_GT(peak_before, 0.005);
  EXPECT_LT(peak_after, 1e-3);
  // Paused time is not trial time: the trial still got its full timeout of steps or a hit.
  ASSERT_EQ(rec.trials.size(), 1u);
  const auto& [info, m] = rec.trials[0];
  EXPECT_LE(m.reaching_time_s.value_or(info.end_t_s - info.start_t_s), cfg.task.single_timeout_s + 1e-9);
  if (m.status == "failed") {
    EXPECT_EQ(m.n_steps, static_cast<int>(cfg.task.single_timeout_s / cfg.task.step_s) - 1);
  }
}

TEST(TaskSession, NanSource_StepsSkippedWithAlerts_NoMotion) {
  SessionConfig cfg = one_far_trial(10.0);
  Recorder rec;
  rec.keep_arm = true;
  const double nan_from = 5.0;
  Built b = build(cfg, rec, nullptr, FaultySource::Mode::nan, nan_from, 1e9);
  b.runner->run();
  ASSERT_EQ(b.runner->state(), SessionState::finished);
  ASSERT_EQ(rec.trials.size(), 1u);
  EXPECT_EQ(rec.trials[0].second.status, "failed");
  // Steps decided after the first NaN chunk are skipped: cls -1, the cursor stays, an alert each.
  int skipped = 0;
  const core::Step* first_skip = nullptr;
  for (const auto& s : rec.steps) {
    const double clock_t = rec.trials[0].first.start_t_s + s.t_s - cfg.task.step_s;  // decision time (session = clock)
    if (clock_t > nan_from + 0.1) {
      EXPECT_EQ(s.cls, -1) << "step " << s.k;
    }
    if (s.cls == -1) {
      ++skipped;
      if (!first_skip) first_skip = &s;
      EXPECT_EQ(s.velocity_px_s(), Eigen::Vector2d::Zero());
      EXPECT_EQ(s.cursor_px(), first_skip->cursor_px());
      EXPECT_LT((s.tcp_mm() - first_skip->tcp_mm()).norm(), 1.0);
    }
  }
  EXPECT_GE(skipped, 8);
  EXPECT_EQ(rec.count_alerts("decoder.skipped"), skipped);
  ASSERT_NE(first_skip, nullptr);
  // The arm is still a step after the first skip.
  const double still_from = rec.trials[0].first.start_t_s + first_skip->t_s;
  for (const auto& s : rec.arm) {
    if (s.t_s > still_from && s.t_s < rec.trials[0].first.end_t_s) {
      ASSERT_LT(s.tcp_velocity_mps.norm(), 1e-3) << "t " << s.t_s;
    }
  }
}

TEST(TaskSession, ModelForAnotherRate_IsRefusedBeforeRunning) {
  SessionConfig cfg;
  Recorder rec;
  auto clock = std::make_shared<eeg::SimulatedClock>();
  auto vcfg = eeg::VirtualSubjectConfig::for_subject(kSubject);
  vcfg.srate_hz = 1024.0;
  SessionParts parts;
  parts.clock = clock;
  parts.source = std::make_unique<eeg::VirtualSubject>(vcfg, std::make_shared<eeg::ExternalGaze>(), *clock);
  parts.arm = std::make_unique<sim::SimArm>();
  parts.model = trained_model();
  EXPECT_THROW(SessionRunner(cfg, std::move(parts), rec), calib::ModelMismatch);
}

TEST(TaskSession, Realtime_StepsAreHalfASecondApart) {
  SessionConfig cfg;
  cfg.trials = {{{900.0, 120.0}}};
  cfg.task.max_attempts = 1;
  Recorder rec;
  Built b = build(cfg, rec, std::make_shared<eeg::SteadyClock>());
  b.runner->start();
  ASSERT_TRUE(wait_until(
      [&] {
        std::lock_guard l(rec.mu);
        return rec.step_wall_s.size() >= 6;
      },
      std::chrono::steady_clock::now() + std::chrono::seconds(10), std::chrono::milliseconds(5)));
  b.runner->stop();
  b.runner->join();
  EXPECT_EQ(b.runner->state(), SessionState::stopped);
  std::vector<double> err_ms;
  {
    std::lock_guard l(rec.mu);
    for (std::size_t i = 1; i < rec.step_wall_s.size(); ++i)
      err_ms.push_back(std::abs(rec.step_wall_s[i] - rec.step_wall_s[i - 1] - cfg.task.step_s) * 1000.0);
  }
  std::sort(err_ms.begin(), err_ms.end());
  const double p99 = err_ms[static_cast<std::size_t>(std::ceil(0.99 * static_cast<double>(err_ms.size()))) - 1];
  std::printf("realtime: %zu step periods, |period - 0.5 s| median %.3f ms, p99 %.3f ms, max %.3f ms\n", err_ms.size(),
              err_ms[err_ms.size() / 2], p99, err_ms.back());
  EXPECT_LT(err_ms.back(), 20.0);
}


TEST(TaskSession, PauseFromAnotherThread_ArmStillAndTrialTimeFrozen) {
  SessionConfig cfg = one_far_trial(12.0);
  Recorder rec;
  rec.keep_arm = true;
  Built b = build(cfg, rec);
  b.runner->start();
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  wait_until([&] { return b.runner->counts().steps >= 6; }, deadline);
  b.runner->pause();
  wait_until([&] { return b.runner->state() == SessionState::paused; }, deadline);
  const double paused_at = b.clock->now_s();
  // Let simulated time run on (the loop keeps ticking, the EEG keeps being drained).
  wait_until([&] { return b.clock->now_s() >= paused_at + 5.0; }, deadline);
  const int steps_in_pause = b.runner->counts().steps;
  const double resumed_at = b.clock->now_s();
  b.runner->resume();
  b.runner->join();
  ASSERT_EQ(b.runner->state(), SessionState::finished);
  EXPECT_TRUE(rec.went_through(SessionState::paused));
  EXPECT_GE(steps_in_pause, 6);
  // Step times go on 0.5 s apart across the pause: it is not trial time.
  for (std::size_t i = 1; i < rec.steps.size(); ++i) EXPECT_DOUBLE_EQ(rec.steps[i].t_s - rec.steps[i - 1].t_s, 0.5);
  ASSERT_EQ(rec.trials.size(), 1u);
  // Session time (the trial's end) lags clock time by the pause (the clock started with the
  // session): the pause as the loop applied it, from the clock at its state changes (this
  // thread's own readings of the clock lag the loop by however long it was descheduled).
  double pause_from = NAN, pause_to = NAN;
  for (std::size_t i = 0; i < rec.states.size(); ++i) {
    if (rec.states[i].first == SessionState::paused && std::isnan(pause_from)) pause_from = rec.state_clock_s[i];
    if (rec.states[i].first == SessionState::running && !std::isnan(pause_from) && std::isnan(pause_to))
      pause_to = rec.state_clock_s[i];
  }
  ASSERT_FALSE(std::isnan(pause_from) || std::isnan(pause_to));
  EXPECT_GE(pause_to - pause_from, resumed_at - paused_at - 1e-9);  // at least what this thread saw
  EXPECT_NEAR(rec.trial_end_clock_s[0] - rec.trials[0].first.end_t_s, pause_to - pause_from, cfg.tick_s + 1e-9);
  double peak = 0;
  for (const auto& s : rec.arm)
    if (s.t_s > paused_at + 0.25 && s.t_s < resumed_at - 0.1) peak = std::max(peak, s.tcp_velocity_mps.norm());
  EXPECT_LT(peak, 1e-3);
}

TEST(TaskSession, SourceThrows_SessionFailsWithTheReason_ArmStopped) {
  SessionConfig cfg;
  cfg.trials = {{{900.0, 120.0}}};
  Recorder rec;
  Built b = build(cfg, rec, nullptr, FaultySource::Mode::throws, 4.0, 1e9);
  b.runner->run();
  EXPECT_EQ(b.runner->state(), SessionState::failed);
  ASSERT_FALSE(rec.states.empty());
  EXPECT_NE(rec.states.back().second.find("amplifier unplugged"), std::string::npos);
  b.arm->step(0.1);  // the stopl it was given brings it to rest
  EXPECT_LT(b.arm->state().tcp_velocity_mps.norm(), 1e-3);
}

}  // namespace
