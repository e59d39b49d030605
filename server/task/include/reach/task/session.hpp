#pragma once
// The online reaching session: one loop that owns its state, pulls EEG from its source,
// decodes every 0.5 s, turns the decision into a velocity with the session's control method,
// moves the cursor and the arm, runs the single- or multi-target task and its metrics, and tells an observer what happened. Time is injected: the same loop runs at
// wall-clock pace (SteadyClock) for a person and as fast as the CPU allows (SimulatedClock) for
// headless runs. No I/O of its own: the app's observer publishes and stores.
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Core>

#include "reach/calib/model.hpp"
#include "reach/core/step.hpp"
#include "reach/core/velocity.hpp"
#include "reach/eeg/source.hpp"
#include "reach/eeg/virtual_subject.hpp"
#include "reach/sim/board.hpp"
#include "reach/sim/robot_arm.hpp"

namespace reach::task {

enum class TaskKind { single, multi };
const char* to_string(TaskKind kind);
TaskKind task_kind_from(const std::string& name);           // throws InvalidArgument("task", ...)
core::ControlMethod method_from(const std::string& name);   // throws InvalidArgument("method", ...)
const char* to_string(core::ControlMethod method);

struct TaskParams {
  TaskKind kind = TaskKind::single;
  double step_s = 0.5;               // Δt of the decision and of eq. 11
  double hit_radius_px = 30.0;       // centre distance counted as on the target
  int hit_steps = 4;                 // consecutive steps on the target make a hit
  double single_timeout_s = 40.0;    // a single-target trial fails after this
  double multi_timeout_s = 200.0;    // a multi-target trial (all its targets) fails after this
  int targets_per_multi_trial = 3;
  int max_attempts = 3;              // a failed single-target trial is repeated up to this many tries
  double target_radius_px = 25.0;    // drawn targets keep this far from the edges
  double cursor_radius_px = 15.0;
  double rest_s = 3.0;               // between trials: no target, the cursor (and arm) go back
  double arm_settle_mm = 2.0;        // the rest lasts until the arm is this close to the cursor's point
  double max_rest_s = 15.0;          // ... or this long (then an alert says the arm did not settle)
  void validate() const;             // throws InvalidArgument naming the field
};

// Targets of a session: trials[i] = the targets of trial i (one for single, three for multi),
// uniform inside the workspace at least target_radius_px from the edges, from seed (PortableRng,
// the same numbers on every platform). Single: n_trials = 8 by default, multi: 3.
std::vector<std::vector<Eigen::Vector2d>> draw_targets(const TaskParams& task, int n_trials, std::uint64_t seed,
                                                       const core::Workspace& workspace = {});

// The stimuli a session shows (paper_stimuli() indices): all eight for the proposed method;
// for DV and DAV only the four at luminance 255 (the paper: "only high-brightness stimuli were
// used for a fair comparison", brightness plays no part in them). Calibration shows all eight.
std::vector<int> shown_stimuli(core::ControlMethod method);
bool shows_dim_stimuli(core::ControlMethod method);

// A virtual subject following this task in a session of this method: the subject's timing and
// threshold, the gaze path, runs that end when an axis's error is within hit_radius_px / √2
// (both axes done puts the cursor inside the hit circle), the dim stimuli only where shown.
eeg::TaskGaze::Params task_gaze_params(const eeg::SubjectParams& subject, core::ControlMethod method,
                                       eeg::GazePath path, const TaskParams& task);

struct SessionConfig {
  core::ControlMethod method = core::ControlMethod::proposed;
  TaskParams task;
  // Targets per trial, px. Empty: draw_targets(task, 8 or 3, seed).
  std::vector<std::vector<Eigen::Vector2d>> trials;
  std::uint64_t seed = 1;
  core::Workspace workspace;
  sim::Board board;                  // the cursor maps onto it by eq. 12
  double state_rate_hz = 30.0;       // StateFrame rate, session time
  double tick_s = 1.0 / 120.0;       // loop period: pull EEG, advance the arm (session time)
  double stall_s = 1.0;              // no EEG for this long: alert, arm stopped, session paused
  double lead_in_s = 1.0;            // before the first trial, so the decoder window fills
  // How the arm is driven. Trials: speedl at this acceleration; rests: a proportional
  // pull towards the cursor's board point, capped (m/s).
  double arm_accel_mps2 = 0.25;
  double rest_gain_per_s = 2.0;
  double rest_speed_mps = 0.1;
  // Called first on the loop's own thread (start() or run()): lets the app set the thread's
  // scheduling (a fast headless session yields the CPU to realtime ones). May be empty.
  std::function<void()> loop_thread_setup;
  // Called on the loop thread once per tick, before it sleeps: lets the app share the CPU
  // among fast sessions (e.g. a fair gate that bounds how many run at once). May be empty.
  std::function<void()> between_ticks;
  void validate() const;
};

// The parts a session drives. The clock must be the one the source was built with.
struct SessionParts {
  std::shared_ptr<eeg::Clock> clock;             // SteadyClock (realtime) or SimulatedClock (fast)
  std::unique_ptr<eeg::Source> source;
  std::shared_ptr<eeg::TaskGaze> task_gaze;      // virtual subject following the task; may be null
  std::unique_ptr<sim::RobotArm> arm;
  calib::CalibrationModel model;                 // must fit the source (require_compatible)
};

enum class SessionState { created, running, paused, stopped, finished, failed };
const char* to_string(SessionState state);

enum class Phase { lead_in, rest, moving, done };  // moving: a trial is running
const char* to_string(Phase phase);

// ≥ state_rate_hz: what the screens draw.
struct StateFrame {
  double t_s = 0.0;                    // session time (paused time excluded)
  Phase phase = Phase::lead_in;
  int trial_index = -1, attempt = 0;   // -1 outside trials
  int target_index = 0;                // within a multi-target trial
  int n_trials = 0;
  double trial_t_s = 0.0;
  Eigen::Vector2d cursor_px{0, 0};
  std::optional<Eigen::Vector2d> target_px;
  Eigen::Vector2d velocity_px_s{0, 0};
};

// The task's metrics of one trial (the paper's Tables I and III, and the tracking error).
struct TrialMetrics {
  std::string status;                           // "hit" | "failed" | "aborted"
  std::optional<double> reaching_time_s;        // hit only: trial time of the hit (multi: last target's)
  double final_distance_px = 0.0;               // target centre to the last cursor position
  double last4_distance_px = 0.0;               // mean distance of the last 4 positions
  std::optional<bool> deceleration_success;     // all of the last 4 speeds below v_cons
  int failures = 0;                             // failed attempts at this target before this one
  int targets_hit = 0;                          // multi: how many of its targets were hit
  int n_steps = 0;
  double tracking_error_mean_mm = 0.0, tracking_error_final_mm = 0.0;
  double tracking_error_mean_norm = 0.0, tracking_error_final_norm = 0.0;  // by the board diagonal
};

struct TrialInfo {
  int trial_index = 0, attempt = 0;
  TaskKind kind = TaskKind::single;
  core::ControlMethod method = core::ControlMethod::proposed;
  std::vector<Eigen::Vector2d> targets;
  double start_t_s = 0.0, end_t_s = 0.0;        // session time
};

struct Alert {
  std::string kind;      // "eeg.stalled", "eeg.resumed", "eeg.gap", "decoder.skipped",
                         // "arm.stopped", "arm.watchdog", "arm.not_settled", "workspace.edge"
  std::string level;     // "info" | "warning" | "error"
  std::string message;
  double t_s = 0.0;
};

// Called on the session's loop thread, in order. Keep them short (queue, don't block).
class SessionObserver {
public:
  virtual ~SessionObserver() = default;
  virtual void on_state_change(SessionState /*state*/, const std::string& /*reason*/) {}
  virtual void on_frame(const StateFrame&) {}
  virtual void on_step(const core::Step&) {}
  virtual void on_arm(const sim::ArmState&) {}     // at the arm's snapshot rate
  virtual void on_trial_started(const TrialInfo&) {}
  virtual void on_trial_ended(const TrialInfo&, const TrialMetrics&) {}
  virtual void on_alert(const Alert&) {}
};

// Counts for GET /sessions/{id}.
struct SessionCounts {
  int trials_done = 0, hits = 0, failures = 0, steps = 0;
  int current_trial = -1, current_attempt = 0;
  double t_s = 0.0;
};

class SessionRunner {
public:
  // Validates config and parts (model against source: calib::ModelMismatch), builds the decoder
  // and the velocity law. Throws before anything runs.
  SessionRunner(SessionConfig config, SessionParts parts, SessionObserver& observer);
  ~SessionRunner();  // stops and joins
  SessionRunner(const SessionRunner&) = delete;
  SessionRunner& operator=(const SessionRunner&) = delete;

  void start();   // runs the loop on its own thread (once)
  void run();     // or in the caller's thread until finished, stopped or failed
  // Thread-safe requests, taken by the loop at its next tick. pause(): arm stopped, time frozen;
  // stop(): the running trial ends "aborted", arm stopped, state stopped. The reason is what
  // on_state_change reports for the change.
  void pause(const std::string& reason = "paused by request");
  void resume();
  void stop(const std::string& reason = "stopped by request");
  void join();

  SessionState state() const;
  SessionCounts counts() const;
  const SessionConfig& config() const { return config_; }
  // The trial targets actually used (drawn when the config gave none).
  const std::vector<std::vector<Eigen::Vector2d>>& trials() const { return config_.trials; }

private:
  struct Impl;
  SessionConfig config_;
  std::unique_ptr<Impl> impl_;
};

// Metrics of a trial from its steps (pure, for tests and for re-analysis of stored trials).
// steps: in order; v_cons_px_s: the model's constant speed; board diagonal in mm.
TrialMetrics compute_metrics(const std::vector<core::Step>& steps, const std::string& status,
                             double v_cons_px_s, double board_diagonal_mm, int failures);

}  // namespace reach::task
