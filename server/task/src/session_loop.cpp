// The online session loop: session time from the clock, pauses (requested, or while the EEG
// stalls), the EEG drained into the decoder, the arm advanced and watched, and the stop.
#include <algorithm>
#include <cmath>
#include <exception>

#include "reach/core/errors.hpp"
#include "session_impl.hpp"

namespace reach::task {

void SessionRunner::Impl::run_loop() {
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

void SessionRunner::Impl::handle_pause_requests(double now_c) {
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

std::string SessionRunner::Impl::requested_reason(const std::string& reason) const {
  std::lock_guard lock(mu);
  return reason;
}

void SessionRunner::Impl::enter_pause(double now_c, const std::string& reason) {
  pause_start_c = now_c;
  parts.arm->stopl();
  emit_frame();
  set_state(SessionState::paused, reason);
}

void SessionRunner::Impl::leave_pause(double now_c, const std::string& reason) {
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

void SessionRunner::Impl::drain_eeg(double now_c) {
  reader->pump();
  eeg::Pulled p = reader->pull();
  for (const auto& s : p.issues) handle_stream_issue(s, now_c);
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

void SessionRunner::Impl::handle_stream_issue(const eeg::StreamIssue& s, double now_c) {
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

void SessionRunner::Impl::check_arm() {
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

void SessionRunner::Impl::bring_arm_to_rest() {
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

void SessionRunner::Impl::do_stop() {
  if (!paused()) t = parts.clock->now_s() - origin_c - paused_total;
  if (phase == Phase::moving) end_trial(t, "aborted");
  phase = Phase::done;
  trial = -1;
  gaze_clear();
  bring_arm_to_rest();
  update_counts();
  set_state(SessionState::stopped, requested_reason(stop_reason));
}

void SessionRunner::Impl::run_guarded() {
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

void SessionRunner::Impl::fail(const std::string& reason) {
  try {
    parts.arm->stopl();
  } catch (...) {
  }
  set_state(SessionState::failed, reason);
}

}  // namespace reach::task
