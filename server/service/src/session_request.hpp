#pragma once
// POST /sessions from body to parts: the request read field by field, the task it asks for,
// the parts that run it (clock, EEG source, model, arm), the request as accepted (defaults
// filled) and the hello its clients get. Private to the service's sessions.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "reach/db/store.hpp"
#include "reach/eeg/virtual_subject.hpp"
#include "reach/service/context.hpp"
#include "reach/service/devices.hpp"
#include "reach/task/session.hpp"

namespace reach::service {

struct SessionRequest {
  std::int64_t subject_id = 0;
  std::optional<std::int64_t> model_id;  // none: the subject's active model
  std::string method, task, robot, pace;
  std::optional<std::int64_t> seed, n_trials;
  bool autostart = false;
  std::optional<nlohmann::json> targets;
  std::string source_kind;  // virtual | gaze | stream | recording | device
  std::optional<DeviceRequest> device;
  std::optional<std::int64_t> subject_seed;  // virtual and gaze sources
  std::string gaze_path;                     // virtual sources: axis_runs | larger_error
  std::optional<std::int64_t> recording_id;  // recording sources
  bool fast() const { return pace == "fast"; }
};

// Reads the body (400 naming the field of every problem, unknown fields included).
SessionRequest read_session_request(const nlohmann::json& body);

// The model the session decodes with (404 model.not_found, 422 model.none), after the checks
// that need the store but no live session: the subject exists, the pace suits the source, a
// real robot is configured. Fills a virtual subject's seed from the model's calibration.
db::Model resolve_session_request(ServiceContext& ctx, SessionRequest& r);

// The request's seed, or a random one.
std::uint64_t session_seed(const SessionRequest& r);

// The method, task and trials (the request's targets, or drawn from the seed).
task::SessionConfig session_config(const SessionRequest& r, std::uint64_t seed);

// The parts: the clock (the stream's own for a stream source), the EEG source, the model
// loaded for that source's channels (422 calib.model_mismatch) and the arm. `pointer` is set
// for a gaze source (the client's pointer drives the virtual subject's eyes).
task::SessionParts session_parts(ServiceContext& ctx, const SessionRequest& r, const task::SessionConfig& cfg,
                                 const db::Model& model, std::shared_ptr<eeg::ExternalGaze>& pointer);

// The request as stored: every default filled in, the seed and the drawn targets included.
nlohmann::json accepted_request(const SessionRequest& r, const task::SessionConfig& cfg, std::int64_t model_id,
                                std::uint64_t seed);
nlohmann::json source_echo(const SessionRequest& r);  // accepted_request's "source"

// The hello of the session's channel: the stimuli this method shows, the task's geometry.
nlohmann::json session_hello(std::int64_t session_id, const SessionRequest& r, const task::SessionConfig& cfg);

}  // namespace reach::service
