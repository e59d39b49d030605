#include "reach/service/sessions.hpp"

#include <chrono>

#include "cluster.hpp"
#include "live_session.hpp"
#include "reach/eeg/raw_recording.hpp"
#include "reach/service/api_util.hpp"
#include "reach/service/fair_gate.hpp"
#include "reach/service/recordings.hpp"
#include "reach/service/scheduling.hpp"
#include "reach/service/views.hpp"
#include "session_request.hpp"

namespace reach::service {

using nlohmann::json;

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

namespace {
bool live_state(const std::string& state) { return state == "created" || state == "running" || state == "paused"; }
}  // namespace

json SessionManager::owner_url(const db::Session& s) {
  // Only a live session has somewhere to be reached, and only while its owner's row lives.
  if (!s.owner || !live_state(s.state)) return nullptr;
  const auto owner = ctx_.store->server(*s.owner);
  return owner ? json(owner->public_url) : json(nullptr);
}

void SessionManager::require_not_elsewhere(const db::Session& s) {
  if (!s.owner || *s.owner == ctx_.server_id || !live_state(s.state)) return;
  throw elsewhere(*ctx_.store, "session.elsewhere", "session " + std::to_string(s.id) + " runs on", *s.owner,
                  "control and watch it there");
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
            {"owner", opt(s.owner)},
            {"owner_url", owner_url(s)},
            {"ws", "/ws/sessions/" + std::to_string(s.id)}};
  json counts = {{"trials_done", 0}, {"hits", 0}, {"failures", 0}, {"steps", 0},
                 {"current_trial", -1}, {"current_attempt", 0}, {"t_s", 0.0}};
  if (auto live = find(s.id)) {
    // The live session's state: the stored one may lag (e.g. while the store cannot be written).
    if (live->started()) j["state"] = live->state_name();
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
  SessionRequest r = read_session_request(body);
  const db::Model model = resolve_session_request(ctx_, r);
  admit(r);
  const std::uint64_t seed = session_seed(r);
  task::SessionConfig cfg = session_config(r, seed);
  set_pace(cfg, r.fast());
  std::shared_ptr<eeg::ExternalGaze> pointer;
  task::SessionParts parts = session_parts(ctx_, r, cfg, model, pointer);
  require_recording_space(ctx_);
  const db::Session rec = ctx_.store->insert_session(r.subject_id, model.id, accepted_request(r, cfg, model.id, seed));
  std::unique_ptr<KeptRecording> recording = keep_recording(rec, r, parts);
  auto live = std::make_shared<LiveSession>(ctx_, rec, session_hello(rec.id, r, cfg), r.fast(), r.robot == "ur");
  try {
    live->attach(std::move(cfg), std::move(parts), pointer, recording);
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
  ctx_.log->info("session.created", {{"session_id", rec.id}, {"subject_id", r.subject_id}, {"method", r.method},
                                     {"task", r.task}, {"pace", r.pace}, {"source", r.source_kind}});
  if (r.autostart) control(rec.id, "start");
  return get(rec.id);
}

void SessionManager::admit(const SessionRequest& r) {
  if (r.robot == "ur") {
    std::lock_guard lock(mutex_);
    for (const auto& [sid, s] : live_)
      if (s->live() && s->uses_real_robot())
        throw ApiError(409, "session.conflict", "the real robot is in use by session " + std::to_string(sid), "robot");
  }
  if (live_count() >= ctx_.config.max_live_sessions)
    throw ApiError(429, "session.too_many",
                   "already " + std::to_string(ctx_.config.max_live_sessions) + " live sessions (max_live_sessions)");
}

void SessionManager::set_pace(task::SessionConfig& cfg, bool fast) {
  if (!fast) {
    cfg.loop_thread_setup = [] { apply_thread_role(ThreadRole::realtime_loop); };
    return;
  }
  // The loop thread holds a slot of the fast gate, and gives it up every quarter second of
  // session time (30 ticks) to let the next fast session run; the slot is released when the
  // thread ends (thread_local).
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
}

std::unique_ptr<KeptRecording> SessionManager::keep_recording(const db::Session& rec, const SessionRequest& r,
                                                              task::SessionParts& parts) {
  // The session's EEG is kept as it runs: its source writes every chunk it delivers.
  std::unique_ptr<KeptRecording> recording;
  try {
    recording = std::make_unique<KeptRecording>(
        ctx_, r.subject_id, "session", "session-" + std::to_string(rec.id), parts.source->info(),
        json{{"session_id", rec.id}, {"method", r.method}, {"task", r.task}, {"source", source_echo(r)}});
    ctx_.store->set_session_recording(rec.id, recording->id());
  } catch (const std::exception& e) {
    ctx_.store->set_session_state(rec.id, "failed", {{"code", "recording.failed"}, {"message", e.what()}});
    throw ApiError(507, "recordings.unwritable",
                   std::string("the session's EEG cannot be recorded, so it does not start: ") + e.what());
  }
  parts.source = std::make_unique<eeg::RecordedSource>(std::move(parts.source), recording->writer());
  return recording;
}

json SessionManager::control(std::int64_t id, const std::string& action) {
  const auto rec = ctx_.store->session(id);
  if (!rec) throw not_found("session", id);
  auto live = find(id);
  auto conflict = [&](const std::string& state) {
    return ApiError(409, "session.conflict", "cannot " + action + " a session that is " + state);
  };
  if (!live) {
    require_not_elsewhere(*rec);
    throw conflict(rec->state);
  }
  auto& runner = live->runner();
  const auto state = runner.state();
  // Until the service has handled the runner's change away from `from` (the reply shows it).
  auto wait_for = [&](const char* from) {
    for (int i = 0; i < 400 && live->state_name() == from; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  };
  using S = task::SessionState;
  if (action == "start") {
    if (state != S::created || live->started()) throw conflict(task::to_string(state));
    live->mark_started();
    {
      std::lock_guard lock(mutex_);
      live->last_operator_wall_s = wall_s();  // unattended time counts from the start
    }
    runner.start();
    wait_for("created");
  } else if (action == "pause") {
    if (state != S::running) throw conflict(task::to_string(state));
    runner.pause();
    wait_for("running");
  } else if (action == "resume") {
    if (state != S::paused) throw conflict(task::to_string(state));
    runner.resume();
    wait_for("paused");
  } else if (action == "stop") {
    if (state != S::created && state != S::running && state != S::paused) throw conflict(task::to_string(state));
    if (state == S::created && !live->started()) {
      live->mark_started();
      ctx_.store->set_session_state(id, "stopped");
      live->publish({{"type", "session"}, {"state", "stopped"}, {"reason", "stopped before it started"}}, net::Priority::reliable);
      live->handled_stop_before_start();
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
  if (!live && rec) require_not_elsewhere(*rec);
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
  out.push_back(wire_text(json({{"type", "session"}, {"state", live->state_name()}, {"reason", "connected"}})));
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
    c->send(wire_text(error_message(code, message, field)), net::Priority::reliable);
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

void SessionManager::pause_running(const std::string& kind, const std::string& message) {
  std::vector<std::shared_ptr<LiveSession>> running;
  {
    std::lock_guard lock(mutex_);
    for (auto& [id, s] : live_)
      if (s->runner().state() == task::SessionState::running) running.push_back(s);
  }
  for (auto& s : running) s->pause_with_alert(kind, "error", message);
  if (!running.empty()) ctx_.log->error("session.paused", {{"sessions", running.size()}, {"kind", kind}, {"message", message}});
}

void SessionManager::on_store_failure(const std::string& code, const std::string& message) {
  pause_running("db.unwritable", "the database cannot be written (" + code + "): session paused, arm stopped; " + message);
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
