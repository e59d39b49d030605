#include "reach/service/log.hpp"

#include "reach/core/errors.hpp"
#include "reach/service/api_util.hpp"
#include "reach/db/store.hpp"

namespace reach::service {
namespace {
const char* name_of(LogLevel l) {
  switch (l) {
    case LogLevel::debug: return "debug";
    case LogLevel::info: return "info";
    case LogLevel::warning: return "warning";
    case LogLevel::error: return "error";
  }
  return "info";
}

void redact(nlohmann::json& j) {
  if (!j.is_object()) return;
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (it.key() == "token" || it.key() == "authorization") it.value() = "[redacted]";
    else redact(it.value());
  }
}
}  // namespace

LogLevel log_level_from(const std::string& name) {
  if (name == "debug") return LogLevel::debug;
  if (name == "info") return LogLevel::info;
  if (name == "warning") return LogLevel::warning;
  if (name == "error") return LogLevel::error;
  throw InvalidArgument("log_level", "'" + name + "'", "debug | info | warning | error");
}

Logger::Logger(std::ostream& out, bool json, LogLevel min_level) : out_(out), json_(json), min_(min_level) {}

void Logger::log(LogLevel level, const std::string& event, nlohmann::json fields) {
  if (level < min_) return;
  if (!fields.is_object()) fields = nlohmann::json{{"value", fields}};
  redact(fields);
  const std::string ts = db::utc_now();
  std::string line;
  if (json_) {
    nlohmann::json j = {{"ts", ts}, {"level", name_of(level)}, {"event", event}};
    for (auto it = fields.begin(); it != fields.end(); ++it) j[it.key()] = it.value();
    line = wire_text(j);
  } else {
    line = ts + " " + name_of(level) + " " + event;
    for (auto it = fields.begin(); it != fields.end(); ++it)
      line += " " + it.key() + "=" +
              (it.value().is_string() ? it.value().get<std::string>()
                                      : wire_text(it.value()));
  }
  std::lock_guard lock(mutex_);
  out_ << line << '\n' << std::flush;
}

}  // namespace reach::service
