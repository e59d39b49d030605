#include "live_session.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>

#include "reach/service/api_util.hpp"
#include "reach/service/views.hpp"

namespace reach::service {

using nlohmann::json;

double wall_s() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

namespace {
// Server wall clock, Unix ms: lets a client on the same clock measure delivery latency.
double unix_ms() {
  using namespace std::chrono;
  return static_cast<double>(duration_cast<microseconds>(system_clock::now().time_since_epoch()).count()) / 1000.0;
}
}  // namespace

LiveSession::LiveSession(ServiceContext& ctx, db::Session rec, json hello, bool fast, bool real_robot)
    : ctx_(ctx), rec_(std::move(rec)), hello_(std::move(hello)), fast_(fast), real_robot_(real_robot),
      channel_("session/" + std::to_string(rec_.id)) {}

void LiveSession::attach(task::SessionConfig cfg, task::SessionParts parts, std::shared_ptr<eeg::ExternalGaze> gaze,
                         std::unique_ptr<KeptRecording>& recording) {
  gaze_ = std::move(gaze);
  v_cons_ = parts.model.v_cons_px_s;
  step_s_ = cfg.task.step_s;
  runner_ = std::make_unique<task::SessionRunner>(std::move(cfg), std::move(parts), *this);
  recording_ = std::move(recording);
}

LiveSession::~LiveSession() {
  if (runner_) {
    runner_->stop();
    runner_->join();
  }
  if (recording_) recording_->finish({{"ended", "closed"}});  // a session that never started
}

json LiveSession::hello(const std::string& role) const {
  json h = hello_;
  h["role"] = role;
  h["state"] = task::to_string(runner_->state());
  return h;
}

void LiveSession::publish(const json& j, net::Priority p) { ctx_.server->publish(channel_, wire_text(j), p); }

void LiveSession::pause_with_alert(const std::string& kind, const std::string& level, const std::string& message) {
  runner_->pause(message);
  publish({{"type", "alert"}, {"kind", kind}, {"level", level}, {"message", message}, {"t", 0.0}},
          net::Priority::reliable);
  ctx_.writer->enqueue(db::Event{0, rec_.id, level, kind, message, json::object(), ""});
}

void LiveSession::on_state_change(task::SessionState state, const std::string& reason) {
  std::string s = task::to_string(state);
  json error = nullptr;
  if (shutting_down_ && state == task::SessionState::stopped) {
    s = "aborted";
    error = {{"code", "server.shutdown"}, {"message", reason}};
  }
  if (state == task::SessionState::failed) error = {{"code", "session.failed"}, {"message", reason}};
  // An ended session's recording is complete before the session is seen ended, so that whoever
  // reads the session's state finds its recording whole.
  if (!is_live(state)) {
    mark(marker::kSessionEnded, "session " + s + ": " + reason);
    if (recording_) recording_->finish({{"ended", s}});
  }
  try {
    ctx_.store->set_session_state(rec_.id, s, error);
  } catch (const std::exception& e) {
    ctx_.log->error("session.state_not_stored", {{"session_id", rec_.id}, {"state", s}, {"error", e.what()}});
  }
  publish({{"type", "session"}, {"state", s}, {"reason", reason}}, net::Priority::reliable);
  ctx_.log->info("session.state", {{"session_id", rec_.id}, {"state", s}, {"reason", reason}});
  if (state == task::SessionState::running) mark(marker::kSessionRunning, "session " + s + ": " + reason);
  else if (state == task::SessionState::paused) mark(marker::kSessionPaused, "session paused: " + reason);
  std::lock_guard lock(mutex_);
  handled_state_ = s;
}

void LiveSession::mark(int code, const std::string& label) {
  if (!recording_ || recording_failed_) return;
  try {
    recording_->marker(code, label);
  } catch (const std::exception& e) {
    recording_failed_ = true;
    pause_with_alert("recording.failed", "error", std::string("the EEG recording cannot be written: session paused, arm stopped; ") + e.what());
  }
}

void LiveSession::on_frame(const task::StateFrame& f) {
  const double now = wall_s();
  {
    std::lock_guard lock(mutex_);
    // Fast sessions make thousands of frames a second: publish ~40 a second of wall time.
    if (now - last_state_pub_ < kMinPublishInterval_s) return;
    last_state_pub_ = now;
  }
  json msg = state_message(f, runner_->state());
  msg["sent_ms"] = unix_ms();
  std::string text = wire_text(msg);
  {
    std::lock_guard lock(mutex_);
    last_state_ = text;
  }
  ctx_.server->publish(channel_, std::move(text), net::Priority::droppable);
}

void LiveSession::on_arm(const sim::ArmState& a) {
  const double now = wall_s();
  {
    std::lock_guard lock(mutex_);
    if (now - last_arm_pub_ < kMinPublishInterval_s) return;
    last_arm_pub_ = now;
  }
  const std::string text = wire_text(arm_message(a));
  {
    std::lock_guard lock(mutex_);
    last_arm_ = text;
  }
  ctx_.server->publish(channel_, text, net::Priority::droppable);
}

void LiveSession::on_step(const core::Step& s) {
  const auto it = trial_ids_.find({s.trial_index, s.attempt});
  const std::optional<std::int64_t> tid = it == trial_ids_.end() ? std::nullopt : std::optional(it->second);
  if (tid) ctx_.writer->enqueue(to_db_step(s, *tid));
  if (ctx_.decode_latency) ctx_.decode_latency->observe(s.decode_latency_s);
  if (!fast_ && ctx_.realtime_decode_latency) ctx_.realtime_decode_latency->observe(s.decode_latency_s);
  if (!fast_ && ctx_.step_jitter) {
    // Consecutive steps of one trial are step_s apart in session time; in wall time the loop
    // should keep them so (pauses excluded: the trial time then jumps less than the wall).
    const double now = wall_s();
    if (last_step_wall_s_ > 0 && s.k > 0 && std::abs((s.t_s - last_step_t_s_) - step_s_) < 1e-9)
      ctx_.step_jitter->observe(std::abs((now - last_step_wall_s_) - step_s_));
    last_step_wall_s_ = now;
    last_step_t_s_ = s.t_s;
  }
  if (ctx_.steps_total) ++*ctx_.steps_total;
  if (s.cls >= 0) {
    char label[96];
    std::snprintf(label, sizeof label, "decision class=%d d=%.3f speed=%.2f", s.cls, s.d, s.speed_px_s);
    mark(marker::kDecision + s.cls, label);
  } else {
    mark(marker::kDecisionSkipped, "decision skipped");
  }
  // A fast session makes hundreds of steps a second: viewers may lose some, never a trial.
  publish(step_message(s, tid), fast_ ? net::Priority::droppable : net::Priority::reliable);
}

void LiveSession::on_trial_started(const task::TrialInfo& t) {
  db::Trial rec;
  rec.session_id = rec_.id;
  rec.subject_id = rec_.subject_id;
  rec.method = task::to_string(t.method);
  rec.task = task::to_string(t.kind);
  rec.index = t.trial_index;
  rec.attempt = t.attempt;
  rec.targets = targets_json(t.targets);
  rec.start_t_s = t.start_t_s;
  std::optional<std::int64_t> id;
  try {
    id = ctx_.store->insert_trial(rec).id;
    trial_ids_[{t.trial_index, t.attempt}] = *id;
  } catch (const std::exception& e) {
    ctx_.log->error("trial.not_stored", {{"session_id", rec_.id}, {"error", e.what()}});
  }
  mark(marker::kTrialStart, "trial " + std::to_string(t.trial_index) + " attempt " + std::to_string(t.attempt) +
                                " targets " + rec.targets.dump());
  publish({{"type", "trial"},
           {"event", "started"},
           {"trial_id", opt(id)},
           {"trial_index", t.trial_index},
           {"attempt", t.attempt},
           {"targets", rec.targets}},
          net::Priority::reliable);
}

void LiveSession::on_trial_ended(const task::TrialInfo& t, const task::TrialMetrics& m) {
  const auto it = trial_ids_.find({t.trial_index, t.attempt});
  const json metrics = metrics_json(m);
  std::optional<std::int64_t> id;
  if (it != trial_ids_.end()) {
    id = it->second;
    try {
      ctx_.writer->flush();  // the trial's steps first, so a reader never sees an ended trial missing steps
      ctx_.store->finish_trial(*id, m.status, metrics, t.end_t_s);
    } catch (const std::exception& e) {
      ctx_.log->error("trial.not_stored", {{"session_id", rec_.id}, {"trial_id", *id}, {"error", e.what()}});
    }
  }
  if (ctx_.trials_total) ++*ctx_.trials_total;
  mark(m.status == "hit" ? marker::kTrialHit : m.status == "failed" ? marker::kTrialFailed : marker::kTrialAborted,
       "trial " + std::to_string(t.trial_index) + " attempt " + std::to_string(t.attempt) + " " + m.status);
  publish({{"type", "trial"},
           {"event", "ended"},
           {"trial_id", opt(id)},
           {"trial_index", t.trial_index},
           {"attempt", t.attempt},
           {"targets", targets_json(t.targets)},
           {"status", m.status},
           {"metrics", metrics}},
          net::Priority::reliable);
}

void LiveSession::on_alert(const task::Alert& a) {
  db::Event e;
  e.session_id = rec_.id;
  e.level = a.level;
  e.kind = a.kind;
  e.message = a.message;
  e.data = {{"t_s", a.t_s}};
  ctx_.writer->enqueue(e);
  if (ctx_.alerts_total) ++*ctx_.alerts_total;
  if (a.kind != "recording.failed") mark(marker::kAlert, "alert " + a.kind + ": " + a.message);
  publish({{"type", "alert"}, {"kind", a.kind}, {"level", a.level}, {"message", a.message}, {"t", a.t_s}},
          net::Priority::reliable);
  ctx_.log->warning("session.alert", {{"session_id", rec_.id}, {"kind", a.kind}, {"message", a.message}});
}

}  // namespace reach::service
