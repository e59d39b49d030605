#include "reach/service/sessions.hpp"

#include <chrono>
#include <cmath>

#include "reach/calib/model.hpp"
#include "reach/calib/protocol.hpp"
#include "reach/eeg/biosig_reader.hpp"
#include "reach/eeg/file_replay.hpp"
#include "reach/eeg/raw_recording.hpp"
#include "reach/eeg/virtual_subject.hpp"
#include "reach/service/api_util.hpp"
#include "reach/service/devices.hpp"
#include "reach/service/fair_gate.hpp"
#include "reach/service/recordings.hpp"
#include "reach/service/scheduling.hpp"
#include "reach/service/stream_input.hpp"
#include "reach/service/views.hpp"
#include "reach/sim/robot_factory.hpp"
#include "reach/task/session.hpp"

#ifndef REACH_VERSION
#define REACH_VERSION "0.0.0"
#endif

namespace reach::service {

using nlohmann::json;
namespace {

double wall_s() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

// Server wall clock, Unix ms: lets a client on the same clock measure delivery latency.
double unix_ms() {
  using namespace std::chrono;
  return static_cast<double>(duration_cast<microseconds>(system_clock::now().time_since_epoch()).count()) / 1000.0;
}

std::string session_state_text(task::SessionState s) { return task::to_string(s); }

// Targets from the request: single [[x,y],...]; multi [[[x,y],...],...].
std::vector<std::vector<Eigen::Vector2d>> parse_targets(const json& v, task::TaskKind kind, const core::Workspace& ws,
                                                        int per_multi) {
  if (!v.is_array() || v.empty() || v.size() > 50) throw invalid_field("targets", "must be a list of 1..50 trials");
  auto point = [&](const json& p, const std::string& field) {
    if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number())
      throw invalid_field(field, "must be [x, y] in pixels");
    const double x = p[0].get<double>(), y = p[1].get<double>();
    const double r = task::TaskParams{}.target_radius_px;
    if (!std::isfinite(x) || !std::isfinite(y) || x < r || x > ws.width_px - r || y < r || y > ws.height_px - r)
      throw invalid_field(field, "must lie inside the 1060 x 620 px workspace, at least the target radius (25 px) from its edges");
    return Eigen::Vector2d(x, y);
  };
  std::vector<std::vector<Eigen::Vector2d>> out;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::string f = "targets." + std::to_string(i);
    if (kind == task::TaskKind::single) {
      out.push_back({point(v[i], f)});
    } else {
      if (!v[i].is_array() || static_cast<int>(v[i].size()) != per_multi)
        throw invalid_field(f, "must be a list of " + std::to_string(per_multi) + " [x, y] targets");
      std::vector<Eigen::Vector2d> trial;
      for (std::size_t k = 0; k < v[i].size(); ++k) trial.push_back(point(v[i][k], f + "." + std::to_string(k)));
      out.push_back(trial);
    }
  }
  return out;
}

json targets_json(const std::vector<Eigen::Vector2d>& targets) {
  json out = json::array();
  for (const auto& t : targets) out.push_back(json::array({t.x(), t.y()}));
  return out;
}

// A source the session reads from a stored recording (a calibration's .f32 or an uploaded file).
std::unique_ptr<eeg::Source> recording_source(ServiceContext& ctx, std::int64_t recording_id, const eeg::Clock& clock) {
  const auto rec = ctx.store->recording(recording_id);
  if (!rec) throw ApiError(404, "recording.not_found", "no recording with id " + std::to_string(recording_id), "source.recording_id");
  const auto path = ctx.var_dir / rec->path;
  eeg::Recording data;
  if (rec->format == "reach-f32") data = eeg::load_raw(path);
  else if (rec->format == "gdf" || rec->format == "edf" || rec->format == "bdf") data = eeg::read_biosig(path);
  else throw ApiError(422, "request.impossible", "a session cannot replay a ." + rec->format + " recording", "source.recording_id");
  eeg::ReplayOptions opt;
  opt.loop = true;
  return std::make_unique<eeg::FileReplaySource>(std::move(data), clock, opt);
}

}  // namespace

// A fast loop thread's hold on the gate, released when the thread ends.
struct GateSlot {
  explicit GateSlot(FairGate& g) : gate(g) { gate.acquire(); }
  ~GateSlot() { gate.release(); }
  FairGate& gate;
};
std::unique_ptr<GateSlot>& gate_slot() {
  thread_local std::unique_ptr<GateSlot> slot;
  return slot;
}

// -------------------------------------------------------------------------------------------
class LiveSession final : public task::SessionObserver {
public:
  LiveSession(ServiceContext& ctx, db::Session rec, json hello, bool fast, bool real_robot)
      : ctx_(ctx), rec_(std::move(rec)), hello_(std::move(hello)), fast_(fast), real_robot_(real_robot),
        channel_("session/" + std::to_string(rec_.id)) {}
  bool uses_real_robot() const { return real_robot_; }
  bool uses_stream() const { return hello_.value("source", "") == "stream"; }

  // Takes the recording once the runner is built (the recording stays the caller's to discard
  // when this throws).
  void attach(task::SessionConfig cfg, task::SessionParts parts, std::shared_ptr<eeg::ExternalGaze> gaze,
              std::unique_ptr<KeptRecording>& recording) {
    gaze_ = std::move(gaze);
    v_cons_ = parts.model.v_cons_px_s;
    step_s_ = cfg.task.step_s;
    runner_ = std::make_unique<task::SessionRunner>(std::move(cfg), std::move(parts), *this);
    recording_ = std::move(recording);
  }
  ~LiveSession() override {
    if (runner_) {
      runner_->stop();
      runner_->join();
    }
    if (recording_) recording_->finish({{"ended", "closed"}});  // a session that never started
  }

  std::int64_t id() const { return rec_.id; }
  std::int64_t subject_id() const { return rec_.subject_id; }
  task::SessionRunner& runner() { return *runner_; }
  bool started() const { return started_.load(); }
  bool live() const {
    const auto s = runner_->state();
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
  void pause_with_alert(const std::string& kind, const std::string& level, const std::string& message) {
    runner_->pause(message);
    publish({{"type", "alert"}, {"kind", kind}, {"level", level}, {"message", message}, {"t", 0.0}},
            net::Priority::reliable);
    ctx_.writer->enqueue(db::Event{0, rec_.id, level, kind, message, json::object(), ""});
  }
  void set_shutting_down() { shutting_down_ = true; }
  json hello(const std::string& role) const {
    json h = hello_;
    h["role"] = role;
    h["state"] = session_state_text(runner_->state());
    return h;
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
  void on_state_change(task::SessionState state, const std::string& reason) override {
    std::string s = session_state_text(state);
    json error = nullptr;
    if (shutting_down_ && state == task::SessionState::stopped) {
      s = "aborted";
      error = {{"code", "server.shutdown"}, {"message", reason}};
    }
    if (state == task::SessionState::failed) error = {{"code", "session.failed"}, {"message", reason}};
    try {
      ctx_.store->set_session_state(rec_.id, s, error);
    } catch (const std::exception& e) {
      ctx_.log->error("session.state_not_stored", {{"session_id", rec_.id}, {"state", s}, {"error", e.what()}});
    }
    publish({{"type", "session"}, {"state", s}, {"reason", reason}}, net::Priority::reliable);
    ctx_.log->info("session.state", {{"session_id", rec_.id}, {"state", s}, {"reason", reason}});
    if (state == task::SessionState::running) mark(marker::kSessionRunning, "session " + s + ": " + reason);
    else if (state == task::SessionState::paused) mark(marker::kSessionPaused, "session paused: " + reason);
    else if (state != task::SessionState::created) {
      mark(marker::kSessionEnded, "session " + s + ": " + reason);
      if (recording_) recording_->finish({{"ended", s}});
    }
  }

  // A marker in the session's recording. The recording is the session's record of its EEG: when
  // it cannot be written the session pauses (the arm stops) rather than run unrecorded.
  void mark(int code, const std::string& label) {
    if (!recording_ || recording_failed_) return;
    try {
      recording_->marker(code, label);
    } catch (const std::exception& e) {
      recording_failed_ = true;
      pause_with_alert("recording.failed", "error", std::string("the EEG recording cannot be written: session paused, arm stopped; ") + e.what());
    }
  }

  void on_frame(const task::StateFrame& f) override {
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

  void on_arm(const sim::ArmState& a) override {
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

  void on_step(const core::Step& s) override {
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

  void on_trial_started(const task::TrialInfo& t) override {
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

  void on_trial_ended(const task::TrialInfo& t, const task::TrialMetrics& m) override {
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

  void on_alert(const task::Alert& a) override {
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

  void publish(const json& j, net::Priority p) { ctx_.server->publish(channel_, wire_text(j), p); }
  double v_cons() const { return v_cons_; }

private:
  static constexpr double kMinPublishInterval_s = 0.025;
  ServiceContext& ctx_;
  db::Session rec_;
  json hello_;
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
  double last_state_pub_ = 0, last_arm_pub_ = 0;
  double v_cons_ = 0;
  double step_s_ = 0.5;
  double last_step_wall_s_ = 0, last_step_t_s_ = 0;  // loop thread only
};

// -------------------------------------------------------------------------------------------
SessionManager::SessionManager(ServiceContext& ctx) : ctx_(ctx), fast_gate_(ctx.config.fast_session_threads) { monitor_ = std::thread([this] { monitor(); }); }

SessionManager::~SessionManager() {
  shutdown();
  stopping_ = true;
  if (monitor_.joinable()) monitor_.join();
}

std::shared_ptr<LiveSession> SessionManager::find(std::int64_t id) {
  std::lock_guard lock(mutex_);
  const auto it = live_.find(id);
  return it == live_.end() ? nullptr : it->second;
}

void SessionManager::reap() {
  // Finished sessions leave memory; their data is in the store. Called with mutex_ held.
  for (auto it = live_.begin(); it != live_.end();) {
    if (!it->second->live() && it->second->started()) it = live_.erase(it);
    else ++it;
  }
}

int SessionManager::in_memory_count() {
  std::lock_guard lock(mutex_);
  return static_cast<int>(live_.size());
}

int SessionManager::live_count() {
  std::lock_guard lock(mutex_);
  int n = 0;
  for (const auto& [id, s] : live_) n += s->live() ? 1 : 0;
  return n;
}

bool SessionManager::subject_live(std::int64_t subject_id) {
  std::lock_guard lock(mutex_);
  for (const auto& [id, s] : live_)
    if (s->subject_id() == subject_id && s->live()) return true;
  return false;
}

bool SessionManager::exists(std::int64_t id) { return ctx_.store->session(id).has_value(); }

bool SessionManager::uses_recording(std::int64_t recording_id) {
  std::vector<std::int64_t> ids;
  {
    std::lock_guard lock(mutex_);
    for (const auto& [id, s] : live_)
      if (s->live()) ids.push_back(id);
  }
  for (const auto id : ids) {
    const auto rec = ctx_.store->session(id);
    if (!rec) continue;
    if (rec->recording_id == recording_id) return true;
    const auto& src = rec->config.value("source", json::object());
    if (src.value("kind", "") == "recording" && src.value("recording_id", std::int64_t{0}) == recording_id) return true;
  }
  return false;
}

json SessionManager::session_json(const db::Session& s) {
  json j = {{"id", s.id},
            {"subject_id", s.subject_id},
            {"model_id", opt(s.model_id)},
            {"state", s.state},
            {"config", s.config},
            {"error", s.error},
            {"created_utc", s.created_utc},
            {"started_utc", opt(s.started_utc)},
            {"ended_utc", opt(s.ended_utc)},
            {"recording_id", opt(s.recording_id)},
            {"ws", "/ws/sessions/" + std::to_string(s.id)}};
  json counts = {{"trials_done", 0}, {"hits", 0}, {"failures", 0}, {"steps", 0},
                 {"current_trial", -1}, {"current_attempt", 0}, {"t_s", 0.0}};
  if (auto live = find(s.id)) {
    // The loop's own state: the stored one may lag (e.g. while the store cannot be written).
    if (live->started()) j["state"] = session_state_text(live->runner().state());
    const auto c = live->runner().counts();
    counts = {{"trials_done", c.trials_done}, {"hits", c.hits},           {"failures", c.failures},
              {"steps", c.steps},             {"current_trial", c.current_trial}, {"current_attempt", c.current_attempt},
              {"t_s", c.t_s}};
  } else {
    // From the store: a finished session's counts.
    db::TrialFilter f;
    f.session_id = s.id;
    db::PageRequest p;
    p.limit = 500;
    int done = 0, hits = 0, failures = 0, steps = 0;
    for (;;) {
      auto page = ctx_.store->trials(f, p);
      for (const auto& t : page.items) {
        if (t.status != "running") ++done;
        hits += t.status == "hit";
        failures += t.status == "failed";
        if (t.metrics.is_object() && t.metrics.contains("n_steps")) steps += t.metrics["n_steps"].get<int>();
      }
      if (!page.next) break;
      p.after_id = *page.next;
    }
    counts["trials_done"] = done;
    counts["hits"] = hits;
    counts["failures"] = failures;
    counts["steps"] = steps;
  }
  j["counts"] = counts;
  return j;
}

json SessionManager::get(std::int64_t id) {
  const auto s = ctx_.store->session(id);
  if (!s) throw not_found("session", id);
  return session_json(*s);
}

json SessionManager::create(const json& body) {
  BodyReader b(body);
  const std::int64_t subject_id = b.integer("subject_id", 1, INT64_MAX);
  const auto model_id = b.opt_integer("model_id", 1, INT64_MAX);
  const std::string method = b.choice("method", {"proposed", "dav", "dv"});
  const std::string task_name = b.choice("task", {"single", "multi"});
  const std::string robot = b.choice("robot", {"sim", "ur"}, "sim");
  const std::string pace = b.choice("pace", {"realtime", "fast"}, "realtime");
  const auto seed_in = b.opt_integer("seed", 0, INT64_MAX);
  const auto n_trials_in = b.opt_integer("n_trials", 1, 50);
  const bool autostart = b.opt_bool("autostart").value_or(false);
  const json* targets_in = b.opt_value("targets");
  const json& source_in = b.object("source");
  BodyReader sb(source_in, "source.");
  const std::string source_kind = sb.choice("kind", {"virtual", "gaze", "stream", "recording", "device"});
  std::optional<DeviceRequest> device;
  if (source_kind == "device") device = read_device_source(sb);
  std::optional<std::int64_t> subject_seed, recording_id;
  if (source_kind == "virtual" || source_kind == "gaze") subject_seed = sb.opt_integer("subject_seed", 0, INT64_MAX);
  // How the virtual subject looks for the target (eeg::TaskGaze): the paper's runs by default.
  const std::string gaze_path = source_kind == "virtual" ? sb.choice("gaze_path", {"axis_runs", "larger_error"}, "axis_runs") : "";
  if (source_kind == "recording") recording_id = sb.integer("recording_id", 1, INT64_MAX);
  sb.finish();
  b.finish();

  const auto subject = ctx_.store->subject(subject_id);
  if (!subject) throw ApiError(404, "subject.not_found", "no subject with id " + std::to_string(subject_id), "subject_id");
  std::optional<db::Model> model = model_id ? ctx_.store->model(*model_id) : ctx_.store->active_model(subject_id);
  if (model_id && (!model || model->subject_id != subject_id))
    throw ApiError(404, "model.not_found", "subject " + std::to_string(subject_id) + " has no model " + std::to_string(*model_id), "model_id");
  if (!model) throw ApiError(422, "model.none", "subject " + std::to_string(subject_id) + " has no calibrated model; calibrate first", "model_id");
  if ((source_kind == "stream" || source_kind == "device") && pace == "fast")
    throw ApiError(422, "request.impossible", "a live EEG " + source_kind + " runs in real time: use pace realtime", "pace");
  if (robot == "ur" && ctx_.config.ur_host.empty())
    throw ApiError(422, "request.impossible", "robot \"ur\" needs the server's ur_host setting", "robot");
  if (robot == "ur") {
    std::lock_guard lock(mutex_);
    for (const auto& [sid, s] : live_)
      if (s->live() && s->uses_real_robot())
        throw ApiError(409, "session.conflict", "the real robot is in use by session " + std::to_string(sid), "robot");
  }
  if (live_count() >= ctx_.config.max_live_sessions)
    throw ApiError(429, "session.too_many", "already " + std::to_string(ctx_.config.max_live_sessions) + " live sessions (max_live_sessions)");

  // The virtual subject defaults to the one the model was calibrated on.
  if ((source_kind == "virtual" || source_kind == "gaze") && !subject_seed) {
    subject_seed = subject_id;
    if (model->calibration_id)
      if (auto cal = ctx_.store->calibration(*model->calibration_id))
        if (cal->request.contains("source") && cal->request["source"].value("kind", "") == "virtual")
          subject_seed = cal->request["source"].value("subject_seed", static_cast<std::int64_t>(1));
  }
  const std::uint64_t seed =
      seed_in ? static_cast<std::uint64_t>(*seed_in)
              : [] {
                  const std::string r = random_bytes(6);
                  std::uint64_t x = 0;
                  for (unsigned char c : r) x = (x << 8) | c;
                  return x;
                }();

  task::SessionConfig cfg;
  cfg.method = task::method_from(method);
  cfg.task.kind = task::task_kind_from(task_name);
  cfg.seed = seed;
  if (targets_in) {
    cfg.trials = parse_targets(*targets_in, cfg.task.kind, cfg.workspace, cfg.task.targets_per_multi_trial);
    if (n_trials_in && *n_trials_in != static_cast<std::int64_t>(cfg.trials.size()))
      throw invalid_field("n_trials", std::to_string(*n_trials_in) + " differs from the " + std::to_string(cfg.trials.size()) + " trials of targets");
  }
  else cfg.trials = task::draw_targets(cfg.task, static_cast<int>(n_trials_in.value_or(cfg.task.kind == task::TaskKind::single ? 8 : 3)), seed, cfg.workspace);

  // The parts.
  task::SessionParts parts;
  const bool fast = pace == "fast";
  if (fast) {
    // The loop thread holds a slot of the fast gate, and gives it up every quarter second of
    // session time (30 ticks) to let the next fast session run; the slot is released when
    // the thread ends (thread_local).
    FairGate* gate = &fast_gate_;
    cfg.loop_thread_setup = [gate] {
      apply_thread_role(ThreadRole::background);
      gate_slot() = std::make_unique<GateSlot>(*gate);
    };
    cfg.between_ticks = [gate, n = 0]() mutable {
      if (++n % 30 == 0 && gate_slot()) {
        gate->release();
        gate->acquire();
      }
    };
  } else {
    cfg.loop_thread_setup = [] { apply_thread_role(ThreadRole::realtime_loop); };
  }
  if (source_kind == "stream") parts.clock = ctx_.stream->clock();  // the clock that stamps the frames
  else if (fast) parts.clock = std::make_shared<eeg::SimulatedClock>();
  else parts.clock = std::make_shared<eeg::SteadyClock>();
  std::shared_ptr<eeg::ExternalGaze> external;
  if (source_kind == "virtual") {
    const auto vc = eeg::VirtualSubjectConfig::for_subject(static_cast<std::uint64_t>(*subject_seed));
    parts.task_gaze = std::make_shared<eeg::TaskGaze>(
        task::task_gaze_params(vc.subject, cfg.method, eeg::gaze_path_from_string(gaze_path), cfg.task));
    parts.source = std::make_unique<eeg::VirtualSubject>(vc, parts.task_gaze, *parts.clock);
  } else if (source_kind == "gaze") {
    external = std::make_shared<eeg::ExternalGaze>();
    parts.source = std::make_unique<eeg::VirtualSubject>(
        eeg::VirtualSubjectConfig::for_subject(static_cast<std::uint64_t>(*subject_seed)), external, *parts.clock);
  } else if (source_kind == "stream") {
    std::string why;
    parts.source = ctx_.stream->lease(&why);
    if (!parts.source) throw ApiError(409, "stream.busy", why, "source.kind");
  } else if (source_kind == "device") {
    std::vector<std::string> model_channels;
    if (model->model.contains("decoder") && model->model["decoder"].contains("channel_names"))
      model_channels = model->model["decoder"]["channel_names"].get<std::vector<std::string>>();
    parts.source = open_device(ctx_.config, *device, *parts.clock, model_channels);
  } else {
    parts.source = recording_source(ctx_, *recording_id, *parts.clock);
  }
  try {
    parts.model = calib::load_model(model->model, {parts.source->info().srate_hz, parts.source->info().channel_names});
  } catch (const calib::ModelMismatch& e) {
    throw ApiError(422, "calib.model_mismatch", e.what(), "model_id");
  }
  sim::RobotConfig rc;
  rc.kind = robot;
  if (robot == "ur") rc.ur.host = ctx_.config.ur_host;
  try {
    parts.arm = sim::make_robot_arm(rc);
  } catch (const Error& e) {
    throw ApiError(422, "request.impossible", std::string("the robot cannot be used: ") + e.what(), "robot");
  }

  // The accepted request, defaults filled, as stored.
  json targets = json::array();
  for (const auto& trial : cfg.trials) {
    if (cfg.task.kind == task::TaskKind::single) targets.push_back(json::array({trial[0].x(), trial[0].y()}));
    else targets.push_back(targets_json(trial));
  }
  json source = device ? device->echo() : json{{"kind", source_kind}};
  if (subject_seed) source["subject_seed"] = *subject_seed;
  if (!gaze_path.empty()) source["gaze_path"] = gaze_path;
  if (recording_id) source["recording_id"] = *recording_id;
  const json accepted = {{"subject_id", subject_id}, {"model_id", model->id},         {"method", method},
                         {"task", task_name},        {"targets", targets},            {"n_trials", cfg.trials.size()},
                         {"source", source},         {"robot", robot},                {"pace", pace},
                         {"seed", seed},             {"autostart", autostart}};
  require_recording_space(ctx_);
  const db::Session rec = ctx_.store->insert_session(subject_id, model->id, accepted);
  // The session's EEG is kept as it runs: its source writes every chunk it delivers.
  std::unique_ptr<KeptRecording> recording;
  try {
    recording = std::make_unique<KeptRecording>(ctx_, subject_id, "session", "session-" + std::to_string(rec.id),
                                                parts.source->info(),
                                                json{{"session_id", rec.id}, {"method", method}, {"task", task_name},
                                                     {"source", source}});
    ctx_.store->set_session_recording(rec.id, recording->id());
  } catch (const std::exception& e) {
    ctx_.store->set_session_state(rec.id, "failed", {{"code", "recording.failed"}, {"message", e.what()}});
    throw ApiError(507, "recordings.unwritable", std::string("the session's EEG cannot be recorded, so it does not start: ") + e.what());
  }
  parts.source = std::make_unique<eeg::RecordedSource>(std::move(parts.source), recording->writer());

  json hello = base_hello("", pace);
  // The stimulus screen draws these only: DV and DAV show the bright four.
  json shown = json::array();
  for (const int i : task::shown_stimuli(cfg.method)) shown.push_back(hello["stimuli"].at(static_cast<std::size_t>(i)));
  hello["stimuli"] = shown;
  hello["session_id"] = rec.id;
  hello["method"] = method;
  hello["task"] = task_name;
  hello["cursor_radius_px"] = cfg.task.cursor_radius_px;
  hello["target_radius_px"] = cfg.task.target_radius_px;
  hello["step_s"] = cfg.task.step_s;
  hello["state_rate_hz"] = cfg.state_rate_hz;
  hello["source"] = source_kind;
  auto live = std::make_shared<LiveSession>(ctx_, rec, hello, fast, robot == "ur");
  try {
    live->attach(std::move(cfg), std::move(parts), external, recording);
  } catch (const Error& e) {
    if (recording) recording->discard();
    ctx_.store->set_session_state(rec.id, "failed", {{"code", e.code()}, {"message", e.what()}});
    throw ApiError(422, "request.impossible", std::string("the session cannot run: ") + e.what());
  }
  {
    std::lock_guard lock(mutex_);
    reap();
    live_[rec.id] = live;
  }
  ctx_.log->info("session.created", {{"session_id", rec.id}, {"subject_id", subject_id}, {"method", method},
                                     {"task", task_name}, {"pace", pace}, {"source", source_kind}});
  if (autostart) control(rec.id, "start");
  return get(rec.id);
}

json SessionManager::control(std::int64_t id, const std::string& action) {
  const auto rec = ctx_.store->session(id);
  if (!rec) throw not_found("session", id);
  auto live = find(id);
  auto conflict = [&](const std::string& state) {
    return ApiError(409, "session.conflict", "cannot " + action + " a session that is " + state);
  };
  if (!live) throw conflict(rec->state);
  auto& runner = live->runner();
  const auto state = runner.state();
  auto wait_for = [&](auto pred) {
    for (int i = 0; i < 400 && !pred(runner.state()); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  };
  using S = task::SessionState;
  if (action == "start") {
    if (state != S::created || live->started()) throw conflict(session_state_text(state));
    live->mark_started();
    {
      std::lock_guard lock(mutex_);
      live->last_operator_wall_s = wall_s();  // unattended time counts from the start
    }
    runner.start();
    wait_for([](S s) { return s != S::created; });
  } else if (action == "pause") {
    if (state != S::running) throw conflict(session_state_text(state));
    runner.pause();
    wait_for([](S s) { return s != S::running; });
  } else if (action == "resume") {
    if (state != S::paused) throw conflict(session_state_text(state));
    runner.resume();
    wait_for([](S s) { return s != S::paused; });
  } else if (action == "stop") {
    if (state != S::created && state != S::running && state != S::paused) throw conflict(session_state_text(state));
    if (state == S::created && !live->started()) {
      live->mark_started();
      ctx_.store->set_session_state(id, "stopped");
      live->publish({{"type", "session"}, {"state", "stopped"}, {"reason", "stopped before it started"}}, net::Priority::reliable);
      runner.stop();
    } else {
      runner.stop();
      runner.join();
    }
  } else {
    throw invalid_field("action", "'" + action + "' is not start | pause | resume | stop");
  }
  ctx_.log->info("session.control", {{"session_id", id}, {"action", action}});
  return get(id);
}

std::vector<std::string> SessionManager::greeting(std::int64_t id, const std::string& role) {
  std::vector<std::string> out;
  auto live = find(id);
  const auto rec = ctx_.store->session(id);
  if (!live) {
    // A session that no longer runs: its hello and final state, then nothing more.
    json h = base_hello(role, "realtime");
    h["session_id"] = id;
    if (rec) {
      h["method"] = rec->config.value("method", "proposed");
      h["task"] = rec->config.value("task", "single");
      h["pace"] = rec->config.value("pace", "realtime");
      h["state"] = rec->state;
    }
    const task::TaskParams tp;
    h["cursor_radius_px"] = tp.cursor_radius_px;
    h["target_radius_px"] = tp.target_radius_px;
    h["step_s"] = tp.step_s;
    h["state_rate_hz"] = task::SessionConfig{}.state_rate_hz;
    out.push_back(wire_text(h));
    out.push_back(wire_text(json({{"type", "session"}, {"state", rec ? rec->state : "aborted"}, {"reason", "the session is not running"}})));
    return out;
  }
  out.push_back(wire_text(live->hello(role)));
  out.push_back(wire_text(json({{"type", "session"}, {"state", session_state_text(live->runner().state())}, {"reason", "connected"}})));
  return out;
}

void SessionManager::on_open(std::int64_t id, const std::shared_ptr<net::WsConnection>& c) {
  auto live = find(id);
  if (!live) return;
  if (auto s = live->latest_state()) c->send(*s, net::Priority::droppable);
  if (auto a = live->latest_arm()) c->send(*a, net::Priority::droppable);
  if (c->role() != "supervisor") {
    std::lock_guard lock(mutex_);
    ++live->operators_connected;
  }
}

void SessionManager::on_close(std::int64_t id, const std::shared_ptr<net::WsConnection>& c) {
  auto live = find(id);
  if (!live || c->role() == "supervisor") return;
  std::lock_guard lock(mutex_);
  if (--live->operators_connected <= 0) {
    live->operators_connected = 0;
    live->last_operator_wall_s = wall_s();
  }
}

void SessionManager::on_message(std::int64_t id, const std::shared_ptr<net::WsConnection>& c, const std::string& text) {
  auto send_error = [&](const std::string& code, const std::string& message, const std::string& field) {
    c->send(wire_text(error_message({400, code, message, field, std::nullopt, false})), net::Priority::reliable);
  };
  json msg;
  try {
    msg = json::parse(text);
  } catch (const json::exception&) {
    return send_error("request.malformed_json", "the message is not valid JSON", "");
  }
  try {
    if (!msg.is_object() || !msg.contains("type") || !msg["type"].is_string())
      throw ApiError(400, "request.missing_field", "every message needs a string \"type\"", "type");
    const std::string type = msg["type"];
    BodyReader b(msg);
    b.string("type", 1, 32);
    if (type == "ping") {
      b.finish();
      c->send(wire_text(json({{"type", "pong"}})), net::Priority::reliable);
      return;
    }
    if (type != "gaze" && type != "frames" && type != "control")
      throw ApiError(400, "ws.unknown_type", "'" + type + "' is not gaze | frames | control | ping", "type");
    if (c->role() == "supervisor")
      throw ApiError(403, "auth.forbidden", "a supervisor may only watch (and ping)");
    auto live = find(id);
    if (type == "gaze") {
      const json* v = b.opt_value("stimulus");
      if (!msg.contains("stimulus")) throw ApiError(400, "request.missing_field", "stimulus is required", "stimulus");
      int stimulus = eeg::kNoGaze;
      if (v) {
        if (!v->is_number_integer() || v->get<int>() < 0 || v->get<int>() > 7)
          throw invalid_field("stimulus", "must be 0..7 or null");
        stimulus = v->get<int>();
      }
      b.finish();
      if (!live || !live->gaze()) throw ApiError(409, "ws.not_applicable", "this session's EEG does not follow the pointer (source kind gaze)", "type");
      // A stimulus this session does not show flickers nowhere: the eyes rest on a dark square.
      live->gaze()->set(stimulus != eeg::kNoGaze && !live->shows(stimulus) ? eeg::kNoGaze : stimulus);
    } else if (type == "frames") {
      db::FrameReport f;
      f.session_id = id;
      f.refresh_hz = b.number("refresh_hz", 1.0, 1000.0);
      f.frames = b.integer("frames", 0, INT64_MAX);
      f.dropped = b.integer("dropped", 0, INT64_MAX);
      const json& iv = b.object("intervals_ms");
      BodyReader ib(iv, "intervals_ms.");
      json intervals;
      for (const char* k : {"mean", "sd", "p99", "max"}) intervals[k] = ib.number(k, 0.0, 1e6);
      ib.finish();
      b.finish();
      f.intervals_ms = intervals;
      if (live) live->last_frames_wall_s = wall_s();
      ctx_.store->insert_frame_report(f);
      if (f.refresh_hz < 2 * 12.0 + 1e-9 && live)
        live->publish({{"type", "alert"}, {"kind", "display.too_slow"}, {"level", "warning"},
                       {"message", "the stimulus display refreshes at " + std::to_string(f.refresh_hz) +
                                       " Hz, too slow for the 12 Hz stimulus"},
                       {"t", 0.0}},
                      net::Priority::reliable);
    } else {
      const std::string action = b.choice("action", {"start", "pause", "resume", "stop"});
      b.finish();
      control(id, action);
    }
  } catch (const std::exception& e) {
    const WireError w = to_wire(e);
    if (w.internal) ctx_.log->error("server.internal", {{"session_id", id}, {"code", w.code}, {"error", e.what()}});
    c->send(wire_text(error_message(w)), net::Priority::reliable);
  }
}

void SessionManager::monitor() {
  // Realtime sessions with nobody at the controls pause after operator_absent_s.
  while (!stopping_) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    {
      // Finished sessions leave memory within a tick, not only at the next create (their
      // data is in the store); destroyed outside the lock (each joins its loop thread).
      std::vector<std::shared_ptr<LiveSession>> done;
      {
        std::lock_guard lock(mutex_);
        for (auto it = live_.begin(); it != live_.end();) {
          if (!it->second->live() && it->second->started()) {
            done.push_back(std::move(it->second));
            it = live_.erase(it);
          } else {
            ++it;
          }
        }
      }
    }
    // A stimulus page that reported frames and fell silent: the subject no longer sees the
    // stimuli, so the decoded EEG means nothing. Pause until an operator resumes.
    if (ctx_.config.stimulus_timeout_s > 0) {
      std::vector<std::shared_ptr<LiveSession>> lost;
      {
        std::lock_guard lock(mutex_);
        for (auto& [id, s] : live_) {
          const double last = s->last_frames_wall_s.load();
          if (s->realtime() && last > 0 && s->runner().state() == task::SessionState::running &&
              wall_s() - last > ctx_.config.stimulus_timeout_s)
            lost.push_back(s);
        }
      }
      for (auto& s : lost) {
        s->last_frames_wall_s = 0.0;  // once; frames again re-arm it
        s->pause_with_alert("display.lost", "error", "the stimulus page stopped reporting frames: session paused");
      }
    }
    if (ctx_.config.operator_absent_s <= 0) continue;
    std::vector<std::shared_ptr<LiveSession>> to_pause;
    {
      std::lock_guard lock(mutex_);
      for (auto& [id, s] : live_)
        if (s->realtime() && s->operators_connected == 0 && s->runner().state() == task::SessionState::running &&
            wall_s() - s->last_operator_wall_s > ctx_.config.operator_absent_s)
          to_pause.push_back(s);
    }
    for (auto& s : to_pause) s->pause_with_alert("operator.absent", "warning", "no operator connected: session paused");
  }
}

void SessionManager::on_store_failure(const std::string& code, const std::string& message) {
  std::vector<std::shared_ptr<LiveSession>> running;
  {
    std::lock_guard lock(mutex_);
    for (auto& [id, s] : live_)
      if (s->runner().state() == task::SessionState::running) running.push_back(s);
  }
  for (auto& s : running)
    s->pause_with_alert("db.unwritable", "error",
                        "the database cannot be written (" + code + "): session paused, arm stopped; " + message);
  if (!running.empty())
    ctx_.log->error("session.paused_for_store", {{"sessions", running.size()}, {"code", code}, {"error", message}});
}

void SessionManager::on_stream_error(const std::string& code, const std::string& message) {
  std::vector<std::shared_ptr<LiveSession>> users;
  {
    std::lock_guard lock(mutex_);
    for (auto& [id, s] : live_)
      if (s->uses_stream() && s->runner().state() == task::SessionState::running) users.push_back(s);
  }
  for (auto& s : users)
    s->pause_with_alert("eeg.bad_input", "error",
                        "the EEG bridge sent bad data (" + code + ": " + message + "): session paused, arm stopped");
}

void SessionManager::shutdown() {
  std::vector<std::shared_ptr<LiveSession>> all;
  {
    std::lock_guard lock(mutex_);
    for (auto& [id, s] : live_) all.push_back(s);
  }
  for (auto& s : all) {
    s->set_shutting_down();
    const auto st = s->runner().state();
    if (st == task::SessionState::created && !s->started()) {
      ctx_.store->set_session_state(s->id(), "aborted",
                                    {{"code", "server.shutdown"}, {"message", "the server stopped before the session started"}});
      s->mark_started();
    }
    s->runner().stop("the server stopped while the session ran");
    s->runner().join();
  }
  std::lock_guard lock(mutex_);
  live_.clear();
}

}  // namespace reach::service
