// One step of a trial in the online session: at each step time the step in flight ends (its
// record, the hit check) and the next decision moves the cursor and the arm; frames show the
// cursor gliding between steps.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>

#include "reach/core/errors.hpp"
#include "session_impl.hpp"

namespace reach::task {

// At a step time T: the step in flight ends (record, hit check), then the next decision.
void SessionRunner::Impl::step_time(double T) {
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

void SessionRunner::Impl::decide(double T) {
  core::Step r;
  r.trial_index = trial;
  r.attempt = attempt;
  r.k = static_cast<int>(steps.size());
  const auto w0 = std::chrono::steady_clock::now();
  std::string why;
  Eigen::Vector2d v = Eigen::Vector2d::Zero();
  const bool ok = decode(r, v, why);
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

// The decision on the decoder's window into r and the cursor velocity v; false (why says it) when
// the window is not usable or the decoder fails.
bool SessionRunner::Impl::decode(core::Step& r, Eigen::Vector2d& v, std::string& why) {
  if (!decoder.ready()) {
    why = "the decoder window is not full (" + std::to_string(decoder.samples_seen()) + " samples)";
    return false;
  }
  if (decoder.samples_seen() < taint_until) {
    why = decoder_error.empty() ? "the window spans a gap in the EEG" : "refused EEG in the window: " + decoder_error;
    return false;
  }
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
    return true;
  } catch (const std::exception& e) {
    why = e.what();
    return false;
  }
}

void SessionRunner::Impl::finish_step(double T) {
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
  check_hit(T);
}

// Hit: centre distance below the radius at hit_steps consecutive steps.
void SessionRunner::Impl::check_hit(double T) {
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

void SessionRunner::Impl::emit_frame() {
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

}  // namespace reach::task
