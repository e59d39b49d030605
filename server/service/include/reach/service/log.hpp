#pragma once
// Structured logs: one JSON object a line ({"ts", "level", "event", ...fields}), or readable
// text when asked (on a terminal). Thread-safe. Never give it a token: fields named "token" or
// "authorization" are replaced by "[redacted]".
#include <mutex>
#include <ostream>
#include <string>

#include <nlohmann/json.hpp>

namespace reach::service {

enum class LogLevel { debug = 0, info = 1, warning = 2, error = 3 };
LogLevel log_level_from(const std::string& name);  // throws InvalidArgument("log_level", ...)

class Logger {
public:
  // json: one object a line; otherwise "ts LEVEL event key=value ...".
  Logger(std::ostream& out, bool json, LogLevel min_level);
  void log(LogLevel level, const std::string& event, nlohmann::json fields = nlohmann::json::object());
  void debug(const std::string& e, nlohmann::json f = nlohmann::json::object()) { log(LogLevel::debug, e, std::move(f)); }
  void info(const std::string& e, nlohmann::json f = nlohmann::json::object()) { log(LogLevel::info, e, std::move(f)); }
  void warning(const std::string& e, nlohmann::json f = nlohmann::json::object()) { log(LogLevel::warning, e, std::move(f)); }
  void error(const std::string& e, nlohmann::json f = nlohmann::json::object()) { log(LogLevel::error, e, std::move(f)); }
  bool enabled(LogLevel level) const { return level >= min_; }

private:
  std::mutex mutex_;
  std::ostream& out_;
  bool json_;
  LogLevel min_;
};

}  // namespace reach::service
