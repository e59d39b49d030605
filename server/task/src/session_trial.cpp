// The trial lifecycle of the online session: the lead-in, a trial's start and end (with its
// metrics and what comes next), and the rest between trials while the arm returns.
#include <algorithm>
#include <cmath>

#include "reach/core/errors.hpp"
#include "session_impl.hpp"

namespace reach::task {

void SessionRunner::Impl::advance_task() {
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

void SessionRunner::Impl::start_trial(double at, int index, int att) {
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

void SessionRunner::Impl::end_trial(double T, const std::string& status) {
  TrialMetrics m = compute_metrics(steps, status, parts.model.v_cons_px_s, diag_mm, attempt);
  m.targets_hit = targets_hit;  // the loop knows it exactly (a hit just before a timeout counts)
  info.end_t_s = T;
  pending = false;
  move_v.setZero();
  count_trial_end(status);
  obs.on_trial_ended(info, m);
  if (status == "aborted") return;
  choose_next_trial(status);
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

void SessionRunner::Impl::count_trial_end(const std::string& status) {
  std::lock_guard lock(mu);
  ++counts_.trials_done;
  if (status == "hit") ++counts_.hits;
  if (status == "failed") ++counts_.failures;
}

// A failed single-target trial is tried again, up to max_attempts; otherwise the next trial.
void SessionRunner::Impl::choose_next_trial(const std::string& status) {
  if (status == "failed" && cfg.task.kind == TaskKind::single && attempt + 1 < cfg.task.max_attempts) {
    next_trial = trial;
    next_attempt = attempt + 1;
  } else {
    next_trial = trial + 1;
    next_attempt = 0;
  }
}

// Rest: the arm goes back to the cursor's board point (capped proportional speedl).
void SessionRunner::Impl::rest_tick() {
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

}  // namespace reach::task
