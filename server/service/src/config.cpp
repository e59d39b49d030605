#include "reach/service/config.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "reach/core/errors.hpp"

extern char** environ;

namespace reach::service {
namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

// "a, b,,c" → {a, b, c}
std::vector<std::string> split_trimmed(const std::string& v) {
  std::vector<std::string> out;
  std::stringstream ss(v);
  for (std::string item; std::getline(ss, item, ',');)
    if (!trim(item).empty()) out.push_back(trim(item));
  return out;
}

std::string env_name(const std::string& key) {
  std::string out = "REACH_";
  for (char c : key) out += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

std::string flag_name(const std::string& key) {
  std::string out = "--";
  for (char c : key) out += c == '_' ? '-' : c;
  return out;
}

// The keys, in the order --help lists them. Defaults are printed from a default ServeConfig.
struct KeyDef {
  const char* name;
  const char* help;
};
const KeyDef kKeys[] = {
    {"bind", "address to listen on (loopback by default; put TLS in front when binding elsewhere)"},
    {"port", "TCP port; 0 picks a free one and prints it"},
    {"db", "SQLite database file (created and migrated on first start)"},
    {"var", "directory for the admin token, recordings and logs (default: the database's directory)"},
    {"web_root", "directory of the built web client (default: the build's web/dist when present)"},
    {"io_threads", "threads running the network I/O"},
    {"worker_threads", "threads running REST handlers (SQLite, files)"},
    {"log_format", "auto | json | text (auto: text on a terminal, JSON lines otherwise)"},
    {"log_level", "debug | info | warning | error"},
    {"allowed_origins", "comma-separated extra origins allowed to open WebSockets"},
    {"metrics_public", "serve /metrics without a token (true | false)"},
    {"max_body_kib", "largest JSON request body, KiB"},
    {"max_upload_mib", "largest recording upload, MiB"},
    {"max_live_sessions", "sessions that may be created, running or paused at once"},
    {"fast_session_threads", "fast (headless) sessions that compute at once; the others wait their turn, so realtime sessions keep their pace"},
    {"ws_send_queue", "messages queued per WebSocket client before old state frames are dropped"},
    {"ws_idle_timeout_s", "a WebSocket silent this long (no frame, no pong) is closed, s"},
    {"auth_failures_per_minute", "failed authentications per client address per minute before 429"},
    {"stimulus_timeout_s", "pause a realtime session when its stimulus page stops reporting frames for this long, s (0: never)"},
    {"operator_absent_s", "pause a realtime session after this long without an operator connected, s (0: never)"},
    {"ur_host", "address of the real UR5 for sessions with robot \"ur\" (empty: refused)"},
    {"max_recordings_gib", "disk the kept recordings (every calibration's and session's EEG) may use, GiB; when reached, calibrations and sessions refuse to start (0: no cap)"},
    {"allowed_devices", "comma-separated eegdev plugins (biosemi, tobiia, datafile) that sessions and calibrations with source kind device may open; a device string can name files, so none by default"},
};

std::string text_of(const ServeConfig& c, const std::string& key) {
  std::ostringstream o;
  if (key == "bind") o << c.bind;
  else if (key == "port") o << c.port;
  else if (key == "db") o << c.db;
  else if (key == "var") o << c.var;
  else if (key == "web_root") o << c.web_root;
  else if (key == "io_threads") o << c.io_threads;
  else if (key == "worker_threads") o << c.worker_threads;
  else if (key == "log_format") o << c.log_format;
  else if (key == "log_level") o << c.log_level;
  else if (key == "allowed_origins") {
    for (std::size_t i = 0; i < c.allowed_origins.size(); ++i) o << (i ? "," : "") << c.allowed_origins[i];
  } else if (key == "metrics_public") o << (c.metrics_public ? "true" : "false");
  else if (key == "max_body_kib") o << c.max_body_kib;
  else if (key == "max_upload_mib") o << c.max_upload_mib;
  else if (key == "max_live_sessions") o << c.max_live_sessions;
  else if (key == "fast_session_threads") o << c.fast_session_threads;
  else if (key == "ws_send_queue") o << c.ws_send_queue;
  else if (key == "ws_idle_timeout_s") o << c.ws_idle_timeout_s;
  else if (key == "auth_failures_per_minute") o << c.auth_failures_per_minute;
  else if (key == "operator_absent_s") o << c.operator_absent_s;
  else if (key == "stimulus_timeout_s") o << c.stimulus_timeout_s;
  else if (key == "ur_host") o << c.ur_host;
  else if (key == "max_recordings_gib") o << c.max_recordings_gib;
  else if (key == "allowed_devices") {
    for (std::size_t i = 0; i < c.allowed_devices.size(); ++i) o << (i ? "," : "") << c.allowed_devices[i];
  }
  return o.str();
}

long long parse_int(const std::string& where, const std::string& v, long long lo, long long hi) {
  std::size_t used = 0;
  long long x = 0;
  try {
    x = std::stoll(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != v.size() || x < lo || x > hi)
    throw InvalidArgument(where, "'" + v + "'", "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return x;
}

double parse_double(const std::string& where, const std::string& v, double lo, double hi) {
  std::size_t used = 0;
  double x = 0;
  try {
    x = std::stod(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != v.size() || !std::isfinite(x) || x < lo || x > hi) {
    std::ostringstream allowed;
    allowed << "a number in [" << lo << ", " << hi << "]";
    throw InvalidArgument(where, "'" + v + "'", allowed.str());
  }
  return x;
}

bool parse_bool(const std::string& where, const std::string& v) {
  if (v == "true" || v == "1" || v == "yes" || v == "on") return true;
  if (v == "false" || v == "0" || v == "no" || v == "off") return false;
  throw InvalidArgument(where, "'" + v + "'", "true or false");
}

std::string parse_choice(const std::string& where, const std::string& v, std::initializer_list<const char*> options) {
  std::string allowed;
  for (const char* o : options) {
    if (v == o) return v;
    allowed += (allowed.empty() ? "" : " | ") + std::string(o);
  }
  throw InvalidArgument(where, "'" + v + "'", allowed);
}

bool is_key(const std::string& key) {
  return std::any_of(std::begin(kKeys), std::end(kKeys), [&](const KeyDef& k) { return key == k.name; });
}

// Sets one key; `where` names the source for errors ("--port", "REACH_PORT", "reach.conf:3").
void set_key(ServeConfig& c, const std::string& key, const std::string& v, const std::string& where) {
  if (key == "bind") {
    if (v.empty()) throw InvalidArgument(where, "''", "an address such as 127.0.0.1 or 0.0.0.0");
    c.bind = v;
  } else if (key == "port") c.port = static_cast<std::uint16_t>(parse_int(where, v, 0, 65535));
  else if (key == "db") {
    if (v.empty()) throw InvalidArgument(where, "''", "a file path");
    c.db = v;
  } else if (key == "var") c.var = v;
  else if (key == "web_root") c.web_root = v;
  else if (key == "io_threads") c.io_threads = static_cast<int>(parse_int(where, v, 1, 64));
  else if (key == "worker_threads") c.worker_threads = static_cast<int>(parse_int(where, v, 1, 64));
  else if (key == "log_format") c.log_format = parse_choice(where, v, {"auto", "json", "text"});
  else if (key == "log_level") c.log_level = parse_choice(where, v, {"debug", "info", "warning", "error"});
  else if (key == "allowed_origins") c.allowed_origins = split_trimmed(v);
  else if (key == "metrics_public") c.metrics_public = parse_bool(where, v);
  else if (key == "max_body_kib") c.max_body_kib = parse_int(where, v, 1, 1 << 20);
  else if (key == "max_upload_mib") c.max_upload_mib = parse_int(where, v, 1, 1 << 20);
  else if (key == "max_live_sessions") c.max_live_sessions = static_cast<int>(parse_int(where, v, 1, 10000));
  else if (key == "fast_session_threads") c.fast_session_threads = static_cast<int>(parse_int(where, v, 1, 256));
  else if (key == "ws_send_queue") c.ws_send_queue = static_cast<int>(parse_int(where, v, 8, 1 << 20));
  else if (key == "ws_idle_timeout_s") c.ws_idle_timeout_s = parse_double(where, v, 1.0, 86400.0);
  else if (key == "auth_failures_per_minute") c.auth_failures_per_minute = static_cast<int>(parse_int(where, v, 1, 1 << 20));
  else if (key == "operator_absent_s") c.operator_absent_s = parse_double(where, v, 0.0, 86400.0);
  else if (key == "stimulus_timeout_s") c.stimulus_timeout_s = parse_double(where, v, 0.0, 86400.0);
  else if (key == "ur_host") c.ur_host = v;
  else if (key == "allowed_devices") c.allowed_devices = split_trimmed(v);
  else if (key == "max_recordings_gib") c.max_recordings_gib = parse_double(where, v, 0.0, 1e6);
  else throw InvalidArgument(where, "unknown key '" + key + "'", "one of the keys `reach serve --help` lists");
}

void apply_file(ServeConfig& c, const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InvalidArgument("--config", "'" + path + "'", "a readable configuration file");
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    const std::string where = path + ":" + std::to_string(n);
    const auto hash = line.find('#');
    // A '#' inside a quoted value stays part of it.
    std::string body = line;
    if (hash != std::string::npos && std::count(line.begin(), line.begin() + static_cast<long>(hash), '"') % 2 == 0)
      body = line.substr(0, hash);
    body = trim(body);
    if (body.empty()) continue;
    const auto eq = body.find('=');
    if (eq == std::string::npos) throw InvalidArgument(where, "'" + body + "'", "key = value");
    // A key is spelled as its flag without the dashes (log-format) or with underscores
    // (log_format): both name the same key.
    std::string key = trim(body.substr(0, eq));
    std::replace(key.begin(), key.end(), '-', '_');
    std::string value = trim(body.substr(eq + 1));
    if (value.size() >= 2 && value.front() == '"' && value.back() == '"') value = value.substr(1, value.size() - 2);
    if (!is_key(key)) throw InvalidArgument(where, "unknown key '" + key + "'", "one of the keys `reach serve --help` lists");
    set_key(c, key, value, where);
  }
}

}  // namespace

std::string ServeConfig::var_dir() const {
  if (!var.empty()) return var;
  const auto parent = std::filesystem::path(db).parent_path();
  return parent.empty() ? std::string(".") : parent.string();
}

const std::vector<ConfigKey>& config_keys() {
  static const std::vector<ConfigKey> keys = [] {
    std::vector<ConfigKey> out;
    const ServeConfig defaults;
    for (const KeyDef& k : kKeys) out.push_back({k.name, text_of(defaults, k.name), k.help});
    return out;
  }();
  return keys;
}

ServeConfig load_config(const std::vector<std::string>& args, const std::map<std::string, std::string>& env,
                        bool* help) {
  if (help) *help = false;
  // Flags first, so --config is known; applied last.
  std::vector<std::pair<std::string, std::string>> flags;  // key, value
  std::string config_file;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--help" || a == "-h") {
      if (help) *help = true;
      continue;
    }
    if (a.rfind("--", 0) != 0) throw UsageError("serve", "'" + a + "'", "--key value or --key=value flags");
    std::string name = a.substr(2), value;
    const auto eq = name.find('=');
    bool has_value = false;
    if (eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
      has_value = true;
    }
    std::replace(name.begin(), name.end(), '-', '_');
    if (name != "config" && !is_key(name))
      throw UsageError("--" + name, "an unknown flag", "one of the flags `reach serve --help` lists");
    if (!has_value) {
      if (i + 1 >= args.size()) throw UsageError("--" + name, "no value", "a value after the flag");
      value = args[++i];
    }
    if (name == "config") config_file = value;
    else flags.emplace_back(name, value);
  }
  ServeConfig c;
  if (!config_file.empty()) apply_file(c, config_file);
  for (const auto& [name, value] : env) {
    if (name.rfind("REACH_", 0) != 0) continue;
    std::string key;
    for (char ch : name.substr(6)) key += static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    // Variables other parts read are not serve keys: the data set folder (tests, eval), the
    // arm's URDF (sim), the load benchmark's knobs.
    if (key == "data_dir" || key == "sim_urdf" || key.rfind("load_", 0) == 0) continue;
    if (!is_key(key)) throw InvalidArgument(name, "an unknown variable", "one of the REACH_* variables `reach serve --help` lists");
    set_key(c, key, value, name);
  }
  for (const auto& [key, value] : flags) set_key(c, key, value, flag_name(key));
  return c;
}

std::map<std::string, std::string> process_environment() {
  std::map<std::string, std::string> out;
  for (char** e = environ; e && *e; ++e) {
    const std::string kv = *e;
    const auto eq = kv.find('=');
    if (eq == std::string::npos) continue;
    if (kv.rfind("REACH_", 0) == 0) out[kv.substr(0, eq)] = kv.substr(eq + 1);
  }
  return out;
}

std::string usage() {
  std::ostringstream o;
  o << "Usage: reach serve [--key value]... [--config FILE]\n\n"
       "Runs the SSVEP Reach service. Each key can also come from the environment (the variable shown)\n"
       "or a config file: lines `key = value`, the key spelled as the flag without its dashes\n"
       "(log-format = text) or with underscores (log_format = text).\n"
       "Precedence: flag > environment > file > default.\n\n";
  for (const ConfigKey& k : config_keys()) {
    o << "  " << flag_name(k.name) << "  (env " << env_name(k.name) << ", file " << flag_name(k.name).substr(2)
      << ", default: " << (k.default_text.empty() ? "\"\"" : k.default_text) << ")\n      " << k.help << "\n";
  }
  o << "  --config FILE\n      read keys from FILE (`key = value` lines, # comments)\n";
  return o.str();
}

}  // namespace reach::service
