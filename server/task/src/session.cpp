// The online session loop (method.md §7–9). One thread owns every piece of state; other threads
// only post requests (pause/resume/stop) and read state()/counts() under a mutex. Session time
// is clock time minus the origin and the paused time, so a SimulatedClock run is bit-for-bit
// reproducible: the only wall-clock read is decode_latency_s.
#include <chrono>
#include <cmath>
#include <exception>

#include "reach/core/errors.hpp"
#include "reach/task/session.hpp"

#include "reach/task/gaze_trace.hpp"

namespace reach::task {

namespace {
constexpr double kEps = 1e-9;               // s: scheduled times vs. times read back from the clock
constexpr double kArmRestSpeed_mps = 1e-4;  // TCP slower than this counts as at rest
constexpr double kMaxStopWait_s = 5.0;      // stopping: give up waiting for rest after this (clock time)
}  // namespace

struct SessionRunner::Impl {
  Impl(SessionConfig& c, SessionParts p, SessionObserver& o)
      : cfg(c), parts(std::move(p)), obs(o), decoder(parts.model.online_params()),
        law(core::make_velocity_law(c.method, parts.model.speed(), parts.model.v_cons_px_s)),
        mapping(c.board, sim::CursorWorkspace{c.workspace.width_px, c.workspace.height_px}) {
    eeg::ReaderLimits lim;
    lim.stall_limit_s = c.stall_s;
    reader = std::make_unique<eeg::SourceReader>(*parts.source, *parts.clock, lim);
    centre = {c.workspace.width_px / 2, c.workspace.height_px / 2};
    cursor = cursor_from = cursor_to = centre;
    diag_mm = c.board.diagonal_m() * 1000.0;
  }

  SessionConfig& cfg;
  SessionParts parts;
  SessionObserver& obs;
  core::OnlineDecoder decoder;
  std::unique_ptr<core::VelocityLaw> law;
  std::unique_ptr<eeg::SourceReader> reader;
  sim::CursorToBoard mapping;
  Eigen::Vector2d centre;
  double diag_mm = 0.0;

  // Shared with other threads.
  std::atomic<bool> req_pause{false}, req_resume{false}, req_stop{false};
  std::string pause_reason = "paused by request", stop_reason = "stopped by request";  // guarded by mu
  std::atomic<bool> started{false};
  mutable std::mutex mu;
  SessionState state_ = SessionState::created;
  SessionCounts counts_;
  std::thread thread;

  // Loop state (loop thread only).
  double origin_c = 0.0, arm_offset = 0.0;    // clock time of session t = 0; arm time − clock time
  double paused_total = 0.0, pause_start_c = 0.0;
  bool user_paused = false, auto_paused = false;
  double t = 0.0;                              // session time
  Phase phase = Phase::lead_in;
  int n_trials = 0;
  int trial = -1, attempt = 0, target_index = 0, on_target = 0, targets_hit = 0;
  int n_decisions = 0;                         // decisions taken in this trial
  double trial_start = 0.0, next_decision = 0.0, next_frame = 0.0, rest_start = 0.0;
  std::vector<core::Step> steps;
  GazeTrace gaze_trace;              // a virtual subject's gaze markers
  std::int64_t stream_end = 0;       // stream index after the last sample given to the decoder
  TrialInfo info;
  Eigen::Vector2d cursor, cursor_from, cursor_to;  // px: now (at the last step end), move of the step in flight
  Eigen::Vector2d move_v = Eigen::Vector2d::Zero(); // px/s, effective (clamped) velocity of the step in flight
  double move_start = 0.0;
  bool pending = false;
  core::Step pending_rec;
  int next_trial = 0, next_attempt = 0;
  bool rest_stopped = false, rest_settled = false;
  bool edge_alerted = false, watchdog_seen = false, disconnected_seen = false;
  std::int64_t taint_until = 0;                // decisions skipped until the decoder has seen this many samples
  std::string decoder_error;

  // ------------------------------------------------------------------------------------------
  void set_state(SessionState s, const std::string& reason) {
    {
      std::lock_guard lock(mu);
      if (state_ == s) return;
      state_ = s;
    }
    obs.on_state_change(s, reason);
  }
  void alert(const std::string& kind, const std::string& level, const std::string& msg) {
    obs.on_alert(Alert{kind, level, msg, t});
  }
  bool paused() const { return user_paused || auto_paused; }
  double to_clock(double session_t) const { return origin_c + paused_total + session_t; }
  eeg::ScreenPoint sp(const Eigen::Vector2d& p) const { return {p.x(), p.y()}; }
  const Eigen::Vector2d& target() const { return cfg.trials[static_cast<std::size_t>(trial)][static_cast<std::size_t>(target_index)]; }
  double timeout() const { return cfg.task.kind == TaskKind::single ? cfg.task.single_timeout_s : cfg.task.multi_timeout_s; }
  void gaze_task() {
    if (parts.task_gaze) parts.task_gaze->set_task(sp(cursor), sp(target()));
  }
  void gaze_clear() {
    if (parts.task_gaze) parts.task_gaze->clear_task();
  }
  void update_counts() {
    std::lock_guard lock(mu);
    counts_.current_trial = phase == Phase::moving ? trial : -1;
    counts_.current_attempt = phase == Phase::moving ? attempt : 0;
    counts_.t_s = t;
  }

  // ------------------------------------------------------------------------------------------
  void run_loop() {
    eeg::Clock& clock = *parts.clock;
    origin_c = clock.now_s();
    arm_offset = parts.arm->time_s() - origin_c;
    parts.arm->set_snapshot_sink([this](const sim::ArmState& s) { obs.on_arm(s); });
    gaze_clear();
    set_state(SessionState::running, "started");
    phase = Phase::lead_in;
    for (;;) {
      const double now_c = clock.now_s();
      if (req_stop.load()) {
        do_stop();
        return;
      }
      handle_pause_requests(now_c);
      drain_eeg(now_c);
      parts.arm->advance_to(now_c + arm_offset);
      check_arm();
      if (!paused()) {
        t = now_c - origin_c - paused_total;
        advance_task();
        if (phase == Phase::done) {
          bring_arm_to_rest();
          set_state(SessionState::finished, "all trials done");
          return;
        }
        if (t >= next_frame - kEps) {
          emit_frame();
          next_frame = (std::floor(t * cfg.state_rate_hz + kEps) + 1.0) / cfg.state_rate_hz;
        }
        update_counts();
      }
      if (cfg.between_ticks) cfg.between_ticks();
      // Wake at the next tick of session time, or earlier at the next step or frame, so the
      // step times are exact (not rounded to ticks).
      if (paused()) {
        clock.sleep_until(now_c + cfg.tick_s);
      } else {
        double wake = (std::floor(t / cfg.tick_s + kEps) + 1.0) * cfg.tick_s;
        if (phase == Phase::moving) wake = std::min(wake, next_decision);
        wake = std::min(wake, next_frame);
        clock.sleep_until(to_clock(wake));
      }
    }
  }

  void handle_pause_requests(double now_c) {
    if (req_pause.exchange(false) && !user_paused) {
      const bool was = paused();
      user_paused = true;
      if (!was) enter_pause(now_c, requested_reason(pause_reason));
    }
    if (req_resume.exchange(false) && user_paused) {
      user_paused = false;
      if (!paused()) leave_pause(now_c, "resumed by request");
    }
  }

  std::string requested_reason(const std::string& reason) const {
    std::lock_guard lock(mu);
    return reason;
  }

  void enter_pause(double now_c, const std::string& reason) {
    pause_start_c = now_c;
    parts.arm->stopl();
    emit_frame();
    set_state(SessionState::paused, reason);
  }

  void leave_pause(double now_c, const std::string& reason) {
    paused_total += now_c - pause_start_c;
    t = now_c - origin_c - paused_total;
    // The step in flight goes on from where its pause left it.
    if (phase == Phase::moving && pending && move_v.squaredNorm() > 0) {
      const double remaining = std::max(0.0, move_start + cfg.task.step_s - t);
      const Eigen::Vector2d v = mapping.velocity_mps(move_v);
      parts.arm->speedl({v.x(), v.y(), 0.0}, cfg.arm_accel_mps2, remaining + cfg.task.step_s);
    }
    set_state(SessionState::running, reason);
  }

  void drain_eeg(double now_c) {
    reader->pump();
    eeg::Pulled p = reader->pull();
    for (const auto& s : p.issues) {
      switch (s.kind) {
        case eeg::StreamIssueKind::stall:
          alert("eeg.stalled", "error", s.message);
          if (!auto_paused) {
            const bool was = paused();
            auto_paused = true;
            if (!was) enter_pause(now_c, "eeg stalled");
          }
          break;
        case eeg::StreamIssueKind::resumed:
          alert("eeg.resumed", "info", s.message);
          if (auto_paused) {
            auto_paused = false;
            if (!paused()) leave_pause(now_c, "eeg resumed");
          }
          break;
        case eeg::StreamIssueKind::gap:
        case eeg::StreamIssueKind::rewind:
        case eeg::StreamIssueKind::overflow:
          // The window straddles a discontinuity until a full window of new samples arrived.
          alert("eeg.gap", "warning", s.message);
          taint_until = std::max(taint_until, decoder.samples_seen() + decoder.window_samples());
          break;
        case eeg::StreamIssueKind::lagging: alert("eeg.lagging", "warning", s.message); break;
        case eeg::StreamIssueKind::ended:  // nothing more will come (a file's end, an amplifier gone)
          alert("eeg.ended", "error", s.message);
          throw Error("eeg.ended", s.message);
      }
    }
    for (const auto& c : p.chunks) {
      gaze_trace.add(c.events);
      stream_end = c.end_sample();
      try {
        decoder.push(c.data.cast<double>());
      } catch (const std::exception& e) {
        // The chunk is refused whole (the decoder checks before filtering): the samples around it
        // do not make a contiguous window.
        decoder_error = e.what();
        taint_until = decoder.samples_seen() + decoder.window_samples();
      }
    }
  }

  void check_arm() {
    const sim::ArmFlags f = parts.arm->state().flags;
    if (f.watchdog_tripped && !watchdog_seen) alert("arm.watchdog", "error", "the arm's watchdog stopped it (no command in time)");
    watchdog_seen = f.watchdog_tripped;
    if (f.disconnected && !disconnected_seen) alert("arm.stopped", "error", "the arm's connection is down");
    disconnected_seen = f.disconnected;
    if (phase == Phase::moving && f.at_boundary && !edge_alerted) {
      alert("workspace.edge", "warning", "the arm is held at the board's edge");
      edge_alerted = true;
    }
  }

  // ------------------------------------------------------------------------------------------
  void advance_task() {
    switch (phase) {
      case Phase::lead_in:
        // Starts once the window is full; a decoder that never fills (refused data) does not hold
        // the session: its steps are skipped with an alert instead.
        if (t >= cfg.lead_in_s - kEps && (decoder.ready() || t >= cfg.lead_in_s + cfg.stall_s - kEps))
          start_trial(t, 0, 0);
        break;
      case Phase::moving:
        while (phase == Phase::moving && t >= next_decision - kEps) step_time(next_decision);
        break;
      case Phase::rest: rest_tick(); break;
      case Phase::done: break;
    }
  }

  void start_trial(double at, int index, int att) {
    phase = Phase::moving;
    trial = index;
    attempt = att;
    target_index = 0;
    on_target = 0;
    targets_hit = 0;
    trial_start = at;
    n_decisions = 0;
    next_decision = at + cfg.task.step_s;
    steps.clear();
    pending = false;
    edge_alerted = false;
    move_v.setZero();
    cursor_from = cursor_to = cursor;
    law->reset();
    info = TrialInfo{};
    info.trial_index = trial;
    info.attempt = attempt;
    info.kind = cfg.task.kind;
    info.method = cfg.method;
    info.targets = cfg.trials[static_cast<std::size_t>(trial)];
    info.start_t_s = at;
    gaze_task();
    update_counts();
    obs.on_trial_started(info);
  }

  // At a step time T: the step in flight ends (record, hit check), then the next decision.
  void step_time(double T) {
    if (pending) {
      finish_step(T);
      if (phase != Phase::moving) return;
    }
    if (T - trial_start >= timeout() - kEps) {
      end_trial(T, "failed");
      return;
    }
    decide(T);
    // From the trial start, not from T: no drift over a long trial.
    ++n_decisions;
    next_decision = trial_start + static_cast<double>(n_decisions + 1) * cfg.task.step_s;
  }

  void decide(double T) {
    core::Step r;
    r.trial_index = trial;
    r.attempt = attempt;
    r.k = static_cast<int>(steps.size());
    const auto w0 = std::chrono::steady_clock::now();
    bool ok = false;
    std::string why;
    Eigen::Vector2d v = Eigen::Vector2d::Zero();
    if (!decoder.ready()) {
      why = "the decoder window is not full (" + std::to_string(decoder.samples_seen()) + " samples)";
    } else if (decoder.samples_seen() < taint_until) {
      why = decoder_error.empty() ? "the window spans a gap in the EEG" : "refused EEG in the window: " + decoder_error;
    } else {
      try {
        const core::Decision dec = decoder.decide();
        const double d = parts.model.posterior_difference(dec);
        if (!std::isfinite(d)) throw NumericalError("posterior difference is not finite");
        v = law->step(dec.class_index, d);
        r.cls = dec.class_index;
        r.rho.assign(dec.rho.data(), dec.rho.data() + dec.rho.size());
        r.alpha = dec.alpha;
        r.d = d;
        r.speed_px_s = law->last_speed();
        r.vx_px_s = v.x();
        r.vy_px_s = v.y();
        ok = true;
      } catch (const std::exception& e) {
        why = e.what();
      }
    }
    r.decode_latency_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    const WindowGaze g = gaze_trace.window(stream_end, decoder.window_samples());
    r.gaze = g.stimulus;
    r.gaze_changes = g.changes;
    cursor_from = cursor;
    move_start = T;
    if (ok) {
      cursor_to = core::cursor_step(cursor, v, cfg.task.step_s, cfg.workspace);
      move_v = (cursor_to - cursor) / cfg.task.step_s;  // the clamped move: the arm follows the cursor
      const Eigen::Vector2d va = mapping.velocity_mps(move_v);
      // duration 2 steps: a safety net should the next command not come.
      parts.arm->speedl({va.x(), va.y(), 0.0}, cfg.arm_accel_mps2, 2 * cfg.task.step_s);
    } else {
      cursor_to = cursor;
      move_v.setZero();
      parts.arm->stopl();
      alert("decoder.skipped", "warning", "step " + std::to_string(r.k) + " skipped: " + why);
    }
    pending_rec = std::move(r);
    pending = true;
  }

  void finish_step(double T) {
    pending = false;
    cursor = cursor_to;
    cursor_from = cursor;
    core::Step r = std::move(pending_rec);
    r.t_s = T - trial_start;
    r.cursor_x_px = cursor.x();
    r.cursor_y_px = cursor.y();
    r.target_x_px = target().x();
    r.target_y_px = target().y();
    const sim::ArmState s = parts.arm->state();
    const Eigen::Vector3d tcp = s.tcp_pose.translation();
    r.tcp_x_mm = tcp.x() * 1000.0;
    r.tcp_y_mm = tcp.y() * 1000.0;
    r.tcp_z_mm = tcp.z() * 1000.0;
    const Eigen::Vector2d projected = mapping.position_m(cursor) * 1000.0;
    r.projected_x_mm = projected.x();
    r.projected_y_mm = projected.y();
    r.tracking_error_mm = mapping.tracking_error(cursor, tcp.head<2>()).mm;
    steps.push_back(r);
    {
      std::lock_guard lock(mu);
      ++counts_.steps;
    }
    obs.on_step(r);
    // Hit: centre distance below the radius at hit_steps consecutive steps.
    on_target = (cursor - target()).norm() < cfg.task.hit_radius_px ? on_target + 1 : 0;
    if (on_target >= cfg.task.hit_steps) {
      ++targets_hit;
      on_target = 0;
      if (target_index + 1 >= static_cast<int>(cfg.trials[static_cast<std::size_t>(trial)].size())) {
        end_trial(T, "hit");
        return;
      }
      ++target_index;  // multi: the next target appears, the cursor stays
    }
    gaze_task();
  }

  void end_trial(double T, const std::string& status) {
    TrialMetrics m = compute_metrics(steps, status, parts.model.v_cons_px_s, diag_mm, attempt);
    m.targets_hit = targets_hit;  // the loop knows it exactly (a hit just before a timeout counts)
    info.end_t_s = T;
    pending = false;
    move_v.setZero();
    {
      std::lock_guard lock(mu);
      ++counts_.trials_done;
      if (status == "hit") ++counts_.hits;
      if (status == "failed") ++counts_.failures;
    }
    obs.on_trial_ended(info, m);
    if (status == "aborted") return;
    // What comes next: a failed single-target trial is tried again, up to max_attempts.
    if (status == "failed" && cfg.task.kind == TaskKind::single && attempt + 1 < cfg.task.max_attempts) {
      next_trial = trial;
      next_attempt = attempt + 1;
    } else {
      next_trial = trial + 1;
      next_attempt = 0;
    }
    law->reset();
    gaze_clear();
    if (next_trial >= n_trials) {
      phase = Phase::done;
      trial = -1;
      update_counts();
      return;
    }
    phase = Phase::rest;
    trial = -1;
    rest_start = T;
    rest_stopped = false;
    rest_settled = false;
    if (cfg.task.kind == TaskKind::single) cursor = centre;
    cursor_from = cursor_to = cursor;
    update_counts();
    rest_tick();
  }

  // Rest: the arm goes back to the cursor's board point (capped proportional speedl).
  void rest_tick() {
    const Eigen::Vector2d goal = mapping.position_m(cursor);
    const sim::ArmState s = parts.arm->state();
    const Eigen::Vector2d err = goal - s.tcp_pose.translation().head<2>();
    const double dist_mm = err.norm() * 1000.0;
    if (dist_mm < cfg.task.arm_settle_mm) {
      if (!rest_stopped) parts.arm->stopl();
      rest_stopped = true;
      rest_settled = true;
    } else {
      Eigen::Vector2d v = cfg.rest_gain_per_s * err;
      if (v.norm() > cfg.rest_speed_mps) v *= cfg.rest_speed_mps / v.norm();
      parts.arm->speedl({v.x(), v.y(), 0.0}, 2 * cfg.arm_accel_mps2, 4 * cfg.tick_s + 0.05);
      rest_stopped = false;
      rest_settled = false;
    }
    const double elapsed = t - rest_start;
    if (elapsed >= cfg.task.rest_s - kEps && rest_settled) {
      start_trial(t, next_trial, next_attempt);
    } else if (elapsed >= cfg.task.max_rest_s - kEps) {
      alert("arm.not_settled", "warning",
            "the arm is still " + detail::to_text(dist_mm) + " mm from the cursor's point after the rest");
      parts.arm->stopl();
      start_trial(t, next_trial, next_attempt);
    }
  }

  void emit_frame() {
    StateFrame f;
    f.t_s = t;
    f.phase = phase;
    f.n_trials = n_trials;
    if (phase == Phase::moving) {
      f.trial_index = trial;
      f.attempt = attempt;
      f.target_index = target_index;
      f.trial_t_s = t - trial_start;
      f.target_px = target();
      // The cursor glides through the step in flight.
      const double a = pending ? std::clamp((t - move_start) / cfg.task.step_s, 0.0, 1.0) : 1.0;
      f.cursor_px = cursor_from + a * (cursor_to - cursor_from);
      f.velocity_px_s = pending ? move_v : Eigen::Vector2d::Zero();
    } else {
      f.cursor_px = cursor;
    }
    obs.on_frame(f);
  }

  // ------------------------------------------------------------------------------------------
  void bring_arm_to_rest() {
    parts.arm->stopl();
    eeg::Clock& clock = *parts.clock;
    const double c0 = clock.now_s();
    for (;;) {
      const double now_c = clock.now_s();
      parts.arm->advance_to(now_c + arm_offset);
      const sim::ArmState s = parts.arm->state();
      if (s.tcp_velocity_mps.norm() < kArmRestSpeed_mps && s.reference_velocity_mps.norm() == 0.0) break;
      if (now_c - c0 > kMaxStopWait_s) {
        alert("arm.stopped", "error", "the arm did not come to rest after stopl");
        break;
      }
      clock.sleep_until(now_c + cfg.tick_s);
    }
  }

  void do_stop() {
    if (!paused()) t = parts.clock->now_s() - origin_c - paused_total;
    if (phase == Phase::moving) end_trial(t, "aborted");
    phase = Phase::done;
    trial = -1;
    gaze_clear();
    bring_arm_to_rest();
    update_counts();
    set_state(SessionState::stopped, requested_reason(stop_reason));
  }

  void run_guarded() {
    try {
      if (cfg.loop_thread_setup) cfg.loop_thread_setup();
      run_loop();
    } catch (const std::exception& e) {
      fail(e.what());
    } catch (...) {
      fail("unknown exception");
    }
    try {
      parts.arm->set_snapshot_sink({});
    } catch (...) {
    }
  }

  void fail(const std::string& reason) {
    try {
      parts.arm->stopl();
    } catch (...) {
    }
    set_state(SessionState::failed, reason);
  }
};

// ---------------------------------------------------------------------------------------------
SessionRunner::SessionRunner(SessionConfig config, SessionParts parts, SessionObserver& observer)
    : config_(std::move(config)) {
  config_.validate();
  require(parts.clock != nullptr, "parts.clock", "null", "a clock");
  require(parts.source != nullptr, "parts.source", "null", "an EEG source");
  require(parts.arm != nullptr, "parts.arm", "null", "a robot arm");
  const auto& si = parts.source->info();
  calib::require_compatible(parts.model, calib::SourceDescription{si.srate_hz, si.channel_names});
  if (config_.trials.empty())
    config_.trials = draw_targets(config_.task, config_.task.kind == TaskKind::single ? 8 : 3, config_.seed,
                                  config_.workspace);
  impl_ = std::make_unique<Impl>(config_, std::move(parts), observer);
  impl_->n_trials = static_cast<int>(config_.trials.size());
}

SessionRunner::~SessionRunner() {
  if (impl_) {
    stop();
    join();
  }
}

void SessionRunner::start() {
  if (impl_->started.exchange(true)) throw Error("task.already_started", "the session was already started");
  impl_->thread = std::thread([this] { impl_->run_guarded(); });
}

void SessionRunner::run() {
  if (impl_->started.exchange(true)) throw Error("task.already_started", "the session was already started");
  impl_->run_guarded();
}

void SessionRunner::pause(const std::string& reason) {
  {
    std::lock_guard lock(impl_->mu);
    impl_->pause_reason = reason;
  }
  impl_->req_pause.store(true);
}
void SessionRunner::resume() { impl_->req_resume.store(true); }
void SessionRunner::stop(const std::string& reason) {
  {
    std::lock_guard lock(impl_->mu);
    impl_->stop_reason = reason;
  }
  impl_->req_stop.store(true);
}

void SessionRunner::join() {
  if (impl_->thread.joinable()) impl_->thread.join();
}

SessionState SessionRunner::state() const {
  std::lock_guard lock(impl_->mu);
  return impl_->state_;
}

SessionCounts SessionRunner::counts() const {
  std::lock_guard lock(impl_->mu);
  return impl_->counts_;
}

}  // namespace reach::task
