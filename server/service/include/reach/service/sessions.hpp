#pragma once
// Live sessions: POST /sessions builds the parts (EEG source, arm, model, clock) and a
// task::SessionRunner; its observer stores trials, steps and alerts and publishes the live
// messages on the WebSocket channel "session/<id>".
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "reach/net/server.hpp"
#include "reach/service/auth.hpp"
#include "reach/service/context.hpp"
#include "reach/service/fair_gate.hpp"

namespace reach::task {
struct SessionConfig;
struct SessionParts;
}  // namespace reach::task

namespace reach::service {

class LiveSession;
class KeptRecording;
struct SessionRequest;

class SessionManager {
public:
  explicit SessionManager(ServiceContext& ctx);
  ~SessionManager();

  nlohmann::json create(const nlohmann::json& body);                  // → Session JSON (201)
  nlohmann::json control(std::int64_t id, const std::string& action);  // start|pause|resume|stop
  nlohmann::json get(std::int64_t id);
  nlohmann::json session_json(const db::Session& s);
  bool subject_live(std::int64_t subject_id);
  int live_count();
  int in_memory_count();  // sessions held in memory: live ones and finished ones not yet reaped

  // WebSocket side of /ws/sessions/{id}.
  bool exists(std::int64_t id);
  // A live session records into it, or replays it.
  bool uses_recording(std::int64_t recording_id);
  // hello and the session's state, sent before the connection joins the channel.
  std::vector<std::string> greeting(std::int64_t id, const std::string& role);
  void on_open(std::int64_t id, const std::shared_ptr<net::WsConnection>& c);
  void on_message(std::int64_t id, const std::shared_ptr<net::WsConnection>& c, const std::string& text);
  void on_close(std::int64_t id, const std::shared_ptr<net::WsConnection>& c);

  // The store cannot be written (the writer's batch failed): every running session is paused
  // (its arm stopped) with an alert; an operator resumes it once the store is back.
  void on_store_failure(const std::string& code, const std::string& message);
  // Every running session pauses (arm stopped) with an error alert of this kind.
  void pause_running(const std::string& kind, const std::string& message);

  // The EEG bridge sent something the stream refuses (proto/eeg-stream.md §3): the running
  // session that uses the stream pauses (arm stopped) with an eeg.bad_input alert.
  void on_stream_error(const std::string& code, const std::string& message);

  // Stops every session (running trials end "aborted", arms stopped) and marks them aborted.
  void shutdown();

private:
  std::shared_ptr<LiveSession> find(std::int64_t id);
  // 409 session.elsewhere when the stored session is live on another server, naming its owner
  // and the owner's public URL.
  void require_not_elsewhere(const db::Session& s);
  // The owner's public URL while the session is live and its owner heartbeats; else null.
  nlohmann::json owner_url(const db::Session& s);
  // 409 when the real robot is in use, 429 beyond max_live_sessions.
  void admit(const SessionRequest& r);
  // The loop thread's role; a fast session's loop takes turns on the fast gate.
  void set_pace(task::SessionConfig& cfg, bool fast);
  // The session's recording, its source wrapped to write into it (507 when it cannot be made).
  std::unique_ptr<KeptRecording> keep_recording(const db::Session& rec, const SessionRequest& r, task::SessionParts& parts);
  void reap();
  void monitor();

  ServiceContext& ctx_;
  std::mutex mutex_;
  std::map<std::int64_t, std::shared_ptr<LiveSession>> live_;
  std::atomic<bool> stopping_{false};
  FairGate fast_gate_;  // how many fast sessions compute at once (fast_session_threads)
  std::thread monitor_;
};

}  // namespace reach::service
