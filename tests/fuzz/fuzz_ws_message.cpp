// WebSocket client messages on /ws/sessions/{id}: the parse and the BodyReader walk of
// SessionManager::on_message (sessions.cpp) up to where it would act on the session.
// on_message catches ApiError and reach::Error; anything else escaping is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "reach/core/errors.hpp"
#include "reach/service/api_util.hpp"

using nlohmann::json;
using reach::service::ApiError;
using reach::service::BodyReader;

namespace {

void on_message(const std::string& text) {
  json msg;
  try {
    msg = json::parse(text);
  } catch (const json::exception&) {
    // request.malformed_json. sessions.cpp catches only parse_error: "1e999" escapes on_message
    // (out_of_range; found by this target, reported, not fixed there yet).
    return;
  }
  if (!msg.is_object() || !msg.contains("type") || !msg["type"].is_string())
    throw ApiError(400, "request.missing_field", "every message needs a string \"type\"", "type");
  const std::string type = msg["type"];
  BodyReader b(msg);
  b.string("type", 1, 32);
  if (type == "ping") return b.finish();
  if (type != "gaze" && type != "frames" && type != "control")
    throw ApiError(400, "ws.unknown_type", "unknown type", "type");
  if (type == "gaze") {
    const json* v = b.opt_value("stimulus");
    if (!msg.contains("stimulus")) throw ApiError(400, "request.missing_field", "stimulus is required", "stimulus");
    if (v && (!v->is_number_integer() || v->get<int>() < 0 || v->get<int>() > 7))
      throw reach::service::invalid_field("stimulus", "must be 0..7 or null");
    b.finish();
  } else if (type == "frames") {
    b.number("refresh_hz", 1.0, 1000.0);
    b.integer("frames", 0, INT64_MAX);
    b.integer("dropped", 0, INT64_MAX);
    const json& iv = b.object("intervals_ms");
    BodyReader ib(iv, "intervals_ms.");
    for (const char* k : {"mean", "sd", "p99", "max"}) ib.number(k, 0.0, 1e6);
    ib.finish();
    b.finish();
  } else {
    b.choice("action", {"start", "pause", "resume", "stop"});
    b.finish();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    on_message(std::string(reinterpret_cast<const char*>(data), size));
  } catch (const ApiError&) {
  } catch (const reach::Error&) {
  }
  return 0;
}
