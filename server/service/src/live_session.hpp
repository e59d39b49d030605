#pragma once
// One live session: the task::SessionRunner with its parts, and the observer that stores its
// trials, steps and alerts, marks them in the session's kept recording and publishes the live
// messages on the WebSocket channel "session/<id>". Private to the service's sessions.
#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "reach/eeg/virtual_subject.hpp"
#include "reach/net/server.hpp"
#include "reach/service/context.hpp"
#include "reach/service/recordings.hpp"
#include "reach/task/session.hpp"

namespace reach::service {

double wall_s();  // steady clock, s: the monitor's and the loop's wall time

class LiveSession final : public task::SessionObserver {
public:
  LiveSession(ServiceContext& ctx, db::Session rec, nlohmann::json hello, bool fast, bool real_robot);
  bool uses_real_robot() const { return real_robot_; }
  bool uses_stream() const { return hello_.value("source", "") == "stream"; }

  // Takes the recording once the runner is built (the recording stays the caller's to discard
  // when this throws).
  void attach(task::SessionConfig cfg, task::SessionParts parts, std::shared_ptr<eeg::ExternalGaze> gaze,
              std::unique_ptr<KeptRecording>& recording);
  ~LiveSession() override;

  std::int64_t id() const { return rec_.id; }
  std::int64_t subject_id() const { return rec_.subject_id; }
  task::SessionRunner& runner() { return *runner_; }
  bool started() const { return started_.load(); }
  bool live() const { return is_live(runner_->state()); }
  static bool is_live(task::SessionState s) {
    return s == task::SessionState::created || s == task::SessionState::running || s == task::SessionState::paused;
  }
  bool realtime() const { return !fast_; }
  eeg::ExternalGaze* gaze() const { return gaze_.get(); }
  // Whether the stimulus screen shows stimulus i (the hello's list).
  bool shows(int stimulus) const {
    for (const auto& st : hello_["stimuli"])
      if (st.value("index", -1) == stimulus) return true;
    return false;
  }
  void mark_started() { started_ = true; }
  // An automatic pause: the arm stops, the session's clients get the alert, the store keeps it
  // as an event (queued, so it lands when a failing store writes again), and the state change
  // carries the same message as its reason.
  void pause_with_alert(const std::string& kind, const std::string& level, const std::string& message);
  void set_shutting_down() { shutting_down_ = true; }
  nlohmann::json hello(const std::string& role) const;  // the session's hello for a client of this role
  // The session's state as the service has handled it: stored, published and, once ended, with
  // its recording finished (the runner's own state changes a moment earlier). The wire's name:
  // "aborted" for a session stopped by the server's shutdown.
  std::string state_name() {
    std::lock_guard lock(mutex_);
    return handled_state_;
  }
  // A session stopped before it started has no state change of the runner's to handle.
  void handled_stop_before_start() {
    std::lock_guard lock(mutex_);
    handled_state_ = "stopped";
  }
  std::optional<std::string> latest_state() {
    std::lock_guard lock(mutex_);
    return last_state_.empty() ? std::nullopt : std::optional<std::string>(last_state_);
  }
  std::optional<std::string> latest_arm() {
    std::lock_guard lock(mutex_);
    return last_arm_.empty() ? std::nullopt : std::optional<std::string>(last_arm_);
  }
  int operators_connected = 0;  // guarded by the manager's mutex
  std::atomic<double> last_frames_wall_s{0.0};  // the stimulus page's last frames report (0: none yet)
  double last_operator_wall_s = wall_s();

  // --- SessionObserver (the loop thread) ---
  void on_state_change(task::SessionState state, const std::string& reason) override;

  void on_frame(const task::StateFrame& f) override;
  void on_arm(const sim::ArmState& a) override;
  void on_step(const core::Step& s) override;
  void on_trial_started(const task::TrialInfo& t) override;
  void on_trial_ended(const task::TrialInfo& t, const task::TrialMetrics& m) override;
  void on_alert(const task::Alert& a) override;

  void publish(const nlohmann::json& j, net::Priority p);
  double v_cons() const { return v_cons_; }

private:
  // A marker in the session's recording. The recording is the session's record of its EEG: when
  // it cannot be written the session pauses (the arm stops) rather than run unrecorded.
  void mark(int code, const std::string& label);

  static constexpr double kMinPublishInterval_s = 0.025;
  ServiceContext& ctx_;
  db::Session rec_;
  nlohmann::json hello_;
  bool fast_, real_robot_;
  std::string channel_;
  std::unique_ptr<KeptRecording> recording_;  // before runner_: its source writes into it
  bool recording_failed_ = false;               // loop thread only
  std::unique_ptr<task::SessionRunner> runner_;
  std::shared_ptr<eeg::ExternalGaze> gaze_;
  std::map<std::pair<int, int>, std::int64_t> trial_ids_;  // loop thread only
  std::atomic<bool> started_{false}, shutting_down_{false};
  std::mutex mutex_;
  std::string last_state_, last_arm_;
  std::string handled_state_ = "created";
  double last_state_pub_ = 0, last_arm_pub_ = 0;
  double v_cons_ = 0;
  double step_s_ = 0.5;
  double last_step_wall_s_ = 0, last_step_t_s_ = 0;  // loop thread only
};

}  // namespace reach::service
