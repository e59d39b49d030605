#pragma once
// The online session loop's state and its pieces: the loop and its pauses (session_loop.cpp), the
// trial lifecycle (session_trial.cpp) and the per-step logic (session_step.cpp). One thread owns
// every piece of state; other threads only post requests (pause/resume/stop) and read
// state()/counts() under a mutex. Session time is clock time minus the origin and the paused
// time, so a SimulatedClock run is bit-for-bit reproducible: the only wall-clock read is
// decode_latency_s. Private to reach_task.
#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "reach/task/gaze_trace.hpp"
#include "reach/task/session.hpp"

namespace reach::task {

struct SessionRunner::Impl {
  static constexpr double kEps = 1e-9;               // s: scheduled times vs. times read back from the clock
  static constexpr double kArmRestSpeed_mps = 1e-4;  // TCP slower than this counts as at rest
  static constexpr double kMaxStopWait_s = 5.0;      // stopping: give up waiting for rest after this (clock time)

  Impl(SessionConfig& c, SessionParts p, SessionObserver& o);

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

  // session_loop.cpp: the loop, pauses, the EEG and the arm.
  void run_loop();
  void handle_pause_requests(double now_c);
  std::string requested_reason(const std::string& reason) const;
  void enter_pause(double now_c, const std::string& reason);
  void leave_pause(double now_c, const std::string& reason);
  void drain_eeg(double now_c);
  void handle_stream_issue(const eeg::StreamIssue& s, double now_c);
  void check_arm();
  void bring_arm_to_rest();
  void do_stop();
  void run_guarded();
  void fail(const std::string& reason);

  // session_trial.cpp: trials start, end, rest between them.
  void advance_task();
  void start_trial(double at, int index, int att);
  void end_trial(double T, const std::string& status);
  void count_trial_end(const std::string& status);
  void choose_next_trial(const std::string& status);
  void rest_tick();

  // session_step.cpp: one step of a trial, and the frames shown meanwhile.
  void step_time(double T);
  void decide(double T);
  bool decode(core::Step& r, Eigen::Vector2d& v, std::string& why);
  void finish_step(double T);
  void check_hit(double T);
  void emit_frame();
};

}  // namespace reach::task
