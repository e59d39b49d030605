// REST JSON bodies: the server's parse_body (nesting bound, content type, object check), then
// the BodyReader walks of POST /sessions and POST /subjects/{id}/calibrations, field for field
// as SessionManager::create and CalibrationManager::create read them before touching the store.
// Any exception other than ApiError is a finding (the server would answer 500).
#include <cstddef>
#include <cstdint>
#include <string>

#include "reach/service/api_util.hpp"

using reach::service::ApiError;
using reach::service::BodyReader;

namespace {

void session_create(const nlohmann::json& body) {  // sessions.cpp, SessionManager::create
  BodyReader b(body);
  b.integer("subject_id", 1, INT64_MAX);
  b.opt_integer("model_id", 1, INT64_MAX);
  b.choice("method", {"proposed", "dav", "dv"});
  b.choice("task", {"single", "multi"});
  b.choice("robot", {"sim", "ur"}, "sim");
  b.choice("pace", {"realtime", "fast"}, "realtime");
  b.opt_integer("seed", 0, INT64_MAX);
  b.opt_integer("n_trials", 1, 50);
  b.opt_bool("autostart");
  b.opt_value("targets");
  const nlohmann::json& source_in = b.object("source");
  BodyReader sb(source_in, "source.");
  const std::string kind = sb.choice("kind", {"virtual", "gaze", "stream", "recording"});
  if (kind == "virtual" || kind == "gaze") sb.opt_integer("subject_seed", 0, INT64_MAX);
  if (kind == "recording") sb.integer("recording_id", 1, INT64_MAX);
  sb.finish();
  b.finish();
}

void calibration_create(const nlohmann::json& body) {  // calibrations.cpp, CalibrationManager::create
  BodyReader b(body);
  const nlohmann::json& src = b.object("source");
  b.number("window_s", 0.5, 4.0, 1.0);
  b.choice("pace", {"realtime", "fast"}, "realtime");
  BodyReader sb(src, "source.");
  const std::string kind = sb.choice("kind", {"virtual", "stream", "recording"});
  if (kind == "virtual") sb.integer("subject_seed", 0, INT64_MAX);
  if (kind == "recording") sb.integer("recording_id", 1, INT64_MAX);
  sb.finish();
  b.finish();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  reach::net::Request r;
  r.method = "POST";
  r.body.assign(reinterpret_cast<const char*>(data), size);
  r.headers = {{"content-type", "application/json"}};
  nlohmann::json body;
  try {
    body = reach::service::parse_body(r);
  } catch (const ApiError&) {
    return 0;
  }
  try {
    session_create(body);
  } catch (const ApiError&) {
  }
  try {
    calibration_create(body);
  } catch (const ApiError&) {
  }
  return 0;
}
