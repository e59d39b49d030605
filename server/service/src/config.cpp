#include "reach/service/config.hpp"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <CLI/CLI.hpp>

#include "reach/core/errors.hpp"
#include "reach/db/store.hpp"

extern char** environ;

namespace reach::service {
namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

std::string dashed(std::string key) {
  std::replace(key.begin(), key.end(), '_', '-');
  return key;
}

std::string env_name(const std::string& key) {
  std::string out = "REACH_";
  for (char c : key) out += c == '-' ? '_' : static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

// Validators whose description is what an error message says was expected.
CLI::Validator integer(long long lo, long long hi) {
  return CLI::Range(lo, hi).description("an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
}
CLI::Validator number(double lo, double hi) {
  std::ostringstream d;
  d << "a number in [" << lo << ", " << hi << "]";
  return CLI::Range(lo, hi).description(d.str());
}
CLI::Validator one_of(std::vector<std::string> options) {
  std::string d;
  for (const auto& o : options) d += (d.empty() ? "" : " | ") + o;
  return CLI::IsMember(std::move(options)).description(d);
}
CLI::Validator not_empty(const std::string& what) {
  return CLI::Validator([](std::string& v) { return v.empty() ? std::string("empty") : std::string(); }, what);
}
const CLI::Validator kBool = one_of({"true", "false", "1", "0", "yes", "no", "on", "off"});

// Whether an App describes the keys (--help: with their variables) or parses one source of
// them. A parsing App reads no environment itself: the environment is load_config's argument,
// applied between the file and the flags.
enum class Use { describe, parse };

// The keys, one line each, in the order --help lists them. Every key is a flag (--log-format),
// an environment variable (REACH_LOG_FORMAT) and a config-file key (log-format or log_format);
// its default is the member's value in a default ServeConfig.
class Keys {
public:
  Keys(CLI::App& app, Use use) : app_(app), use_(use) {}
  template <class T>
  CLI::Option* add(const std::string& key, T& member, const std::string& help) {
    return option(key, member, help)->capture_default_str();
  }
  CLI::Option* add(const std::string& key, bool& member, const std::string& help) {
    return option(key, member, help)->default_str(member ? "true" : "false")->check(kBool);
  }
  CLI::Option* add(const std::string& key, std::vector<std::string>& member, const std::string& help) {
    std::string joined;
    for (const auto& m : member) joined += (joined.empty() ? "" : ",") + m;
    return option(key, member, help)->default_str(joined)->delimiter(',')->allow_extra_args(false);
  }

private:
  template <class T>
  CLI::Option* option(const std::string& key, T& member, const std::string& help) {
    auto* o = app_.add_option("--" + dashed(key), member, help);
    return use_ == Use::describe ? o->envname(env_name(key)) : o;
  }
  CLI::App& app_;
  Use use_;
};

void define_keys(CLI::App& app, ServeConfig& c, Use use = Use::parse) {
  Keys k(app, use);
  k.add("bind", c.bind, "address to listen on (loopback by default; put TLS in front when binding elsewhere)")
      ->check(not_empty("an address such as 127.0.0.1 or 0.0.0.0"));
  k.add("port", c.port, "TCP port; 0 picks a free one and prints it")->check(integer(0, 65535));
  k.add("db", c.db,
        "the store: an SQLite database file (created and migrated on first start), or a PostgreSQL "
        "database as postgresql://USER[:PASSWORD]@HOST[:PORT]/DB?... (libpq's URI; ?host=/socket/dir for a "
        "Unix socket; the database must exist, it is migrated on first start)")
      ->check(not_empty("a file path or a postgresql:// URL"));
  k.add("var", c.var,
        "directory for the admin token, recordings and logs (default: the database file's directory; var with "
        "a PostgreSQL database)");
  k.add("web_root", c.web_root, "directory of the built web client (default: the build's web/dist when present)");
  k.add("io_threads", c.io_threads, "threads running the network I/O")->check(integer(1, 64));
  k.add("worker_threads", c.worker_threads, "threads running REST handlers (SQLite, files)")
      ->check(integer(1, 64));
  k.add("log_format", c.log_format, "auto | json | text (auto: text on a terminal, JSON lines otherwise)")
      ->check(one_of({"auto", "json", "text"}));
  k.add("log_level", c.log_level, "debug | info | warning | error")->check(one_of({"debug", "info", "warning", "error"}));
  k.add("allowed_origins", c.allowed_origins, "comma-separated extra origins allowed to open WebSockets");
  k.add("metrics_public", c.metrics_public, "serve /metrics without a token (true | false)");
  k.add("max_body_kib", c.max_body_kib, "largest JSON request body, KiB")->check(integer(1, 1 << 20));
  k.add("max_upload_mib", c.max_upload_mib, "largest recording upload, MiB")->check(integer(1, 1 << 20));
  k.add("max_live_sessions", c.max_live_sessions, "sessions that may be created, running or paused at once")
      ->check(integer(1, 10000));
  k.add("fast_session_threads", c.fast_session_threads,
        "fast (headless) sessions that compute at once; the others wait their turn, so realtime sessions keep their pace")
      ->check(integer(1, 256));
  k.add("ws_send_queue", c.ws_send_queue, "messages queued per WebSocket client before old state frames are dropped")
      ->check(integer(8, 1 << 20));
  k.add("ws_idle_timeout_s", c.ws_idle_timeout_s, "a WebSocket silent this long (no frame, no pong) is closed, s")
      ->check(number(1, 86400));
  k.add("auth_failures_per_minute", c.auth_failures_per_minute,
        "failed authentications per client address per minute before 429")
      ->check(integer(1, 1 << 20));
  k.add("stimulus_timeout_s", c.stimulus_timeout_s,
        "pause a realtime session when its stimulus page stops reporting frames for this long, s (0: never)")
      ->check(number(0, 86400));
  k.add("operator_absent_s", c.operator_absent_s,
        "pause a realtime session after this long without an operator connected, s (0: never)")
      ->check(number(0, 86400));
  k.add("ur_host", c.ur_host, "address of the real UR5 for sessions with robot \"ur\" (empty: refused)");
  k.add("max_recordings_gib", c.max_recordings_gib,
        "disk the kept recordings (every calibration's and session's EEG) may use, GiB; when reached, "
        "calibrations and sessions refuse to start (0: no cap)")
      ->check(number(0, 1e6));
  k.add("server_id", c.server_id,
        "this server's name among the servers sharing one database: the sessions and calibrations it runs name "
        "it (default: the one kept in <var>/server.id, made at the first start from the host name)");
  k.add("public_url", c.public_url,
        "the URL browsers and clients reach this server at (behind a proxy, the proxy's route to it); other "
        "servers on the database send clients of this server's sessions there (default: http://<bind or host "
        "name>:<port>)");
  k.add("allowed_devices", c.allowed_devices,
        "comma-separated eegdev plugins (biosemi, tobiia, datafile) that sessions and calibrations with source "
        "kind device may open; a device string can name files, so none by default");
}

// A config file read by CLI11's TOML/INI reader, its keys spelled either way (log-format,
// log_format). A '#' starts a comment anywhere on a line.
class ConfigFile : public CLI::ConfigTOML {
public:
  std::vector<CLI::ConfigItem> from_config(std::istream& input) const override {
    auto items = CLI::ConfigTOML::from_config(input);
    for (auto& item : items) item.name = dashed(item.name);
    return items;
  }
};

// Where a key sits in a config file, for error messages ("reach.conf:3").
std::string line_of(const std::string& path, const std::string& key) {
  std::ifstream in(path);
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    const auto eq = line.find('=');
    const std::string name = dashed(trim(line.substr(0, eq)));
    if (name == key || "[" + key + "]" == name) return path + ":" + std::to_string(n);
  }
  return path;
}

// "--port: Value 70000 not in range 0 to 65535" → the option's flag.
std::string option_of(const CLI::Error& e) {
  const std::string m = e.what();
  const auto colon = m.find(": ");
  return colon == std::string::npos ? std::string() : m.substr(0, colon);
}

// What the key's validator expects ("an integer in [0, 65535]"), from its help type name.
std::string expected_of(const CLI::Option& o) {
  const std::string t = o.get_type_name();
  const auto colon = t.find(':');
  return colon == std::string::npos ? t : t.substr(colon + 1);
}

// A value that CLI11 refused, as an invalid argument named by `where` (the flag, the
// variable or the file line that gave it).
[[noreturn]] void refuse(const CLI::App& app, const CLI::Error& e, const std::string& where) {
  const auto* o = app.get_option_no_throw(option_of(e));
  if (!o) throw InvalidArgument(where, "a value", e.what());
  const std::string got = o->results().empty() ? std::string("no value") : "'" + o->results().back() + "'";
  throw InvalidArgument(where, got, expected_of(*o));
}

// Removes blanks around and between list items ("a, b,,c" → a b c).
void tidy(std::vector<std::string>& list) {
  for (auto& item : list) item = trim(item);
  list.erase(std::remove(list.begin(), list.end(), std::string()), list.end());
}

// The file's keys into c. Unknown keys and sections are errors at their line.
void apply_file(ServeConfig& c, const std::string& path) {
  if (!std::filesystem::is_regular_file(path))
    throw InvalidArgument("--config", "'" + path + "'", "a readable configuration file");
  CLI::App app;
  define_keys(app, c);
  app.set_config("--config");
  app.config_formatter(std::make_shared<ConfigFile>());
  for (const auto& item : ConfigFile().from_file(path)) {
    if (!item.parents.empty())
      throw InvalidArgument(line_of(path, item.parents.front()), "a section [" + item.parents.front() + "]",
                            "key = value lines without sections");
    if (!app.get_option_no_throw("--" + item.name))
      throw InvalidArgument(line_of(path, item.name), "unknown key '" + item.name + "'",
                            "one of the keys `reach serve --help` lists");
  }
  try {
    app.parse(std::vector<std::string>{path, "--config"});
  } catch (const CLI::ParseError& e) {
    refuse(app, e, line_of(path, option_of(e).substr(2)));
  }
}

// The REACH_* variables into c, each checked on its own so an error names it.
void apply_environment(ServeConfig& c, const std::map<std::string, std::string>& env) {
  for (const auto& [name, value] : env) {
    if (name.rfind("REACH_", 0) != 0) continue;
    std::string key;
    for (char ch : name.substr(6)) key += ch == '_' ? '-' : static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    // Variables other parts read are not serve keys: the data set folder (tests, eval), the
    // arm's URDF (sim), the load benchmark's knobs.
    if (key == "data-dir" || key == "sim-urdf" || key.rfind("load-", 0) == 0) continue;
    CLI::App app;
    define_keys(app, c);
    if (!app.get_option_no_throw("--" + key))
      throw InvalidArgument(name, "an unknown variable", "one of the REACH_* variables `reach serve --help` lists");
    try {
      app.parse(std::vector<std::string>{value, "--" + key});
    } catch (const CLI::ParseError& e) {
      refuse(app, e, name);
    }
  }
}

// The command line into c; returns the --config file named there (empty: none).
std::string apply_flags(ServeConfig& c, const std::vector<std::string>& args, bool* help) {
  CLI::App app;
  define_keys(app, c);
  std::string config_file;
  app.add_option("--config", config_file, "read keys from FILE (`key = value` lines, # comments)");
  app.set_help_flag();
  app.add_flag("-h,--help", *help);
  app.allow_extras();
  try {
    app.parse(std::vector<std::string>(args.rbegin(), args.rend()));
  } catch (const CLI::ArgumentMismatch& e) {
    throw UsageError(option_of(e), "no value", "a value after the flag");
  } catch (const CLI::ParseError& e) {
    refuse(app, e, option_of(e));
  }
  for (const auto& extra : app.remaining()) {
    if (extra.rfind("--", 0) == 0)
      throw UsageError(extra.substr(0, extra.find('=')), "an unknown flag", "one of the flags `reach serve --help` lists");
    throw UsageError("serve", "'" + extra + "'", "--key value or --key=value flags");
  }
  return config_file;
}

}  // namespace

std::string ServeConfig::var_dir_for(const std::string& db, const std::string& var) {
  if (!var.empty()) return var;
  if (db::is_postgresql_target(db)) return "var";  // a database server: no directory of its own
  const auto parent = std::filesystem::path(db).parent_path();
  return parent.empty() ? std::string(".") : parent.string();
}

const std::vector<ConfigKey>& config_keys() {
  static const std::vector<ConfigKey> keys = [] {
    std::vector<ConfigKey> out;
    ServeConfig defaults;
    CLI::App app;
    define_keys(app, defaults, Use::describe);
    for (const CLI::Option* o : app.get_options()) {
      if (o->get_envname().empty()) continue;  // --help
      std::string name = o->get_lnames().front();
      std::replace(name.begin(), name.end(), '-', '_');
      out.push_back({name, o->get_default_str(), o->get_description()});
    }
    return out;
  }();
  return keys;
}

ServeConfig load_config(const std::vector<std::string>& args, const std::map<std::string, std::string>& env,
                        bool* help) {
  bool wants_help = false;
  // The command line is checked first, so that its mistakes and --config are known; it is
  // applied again last, over the file and the environment.
  ServeConfig scratch;
  const std::string file = apply_flags(scratch, args, &wants_help);
  if (help) *help = wants_help;
  ServeConfig c;
  if (!file.empty()) apply_file(c, file);
  apply_environment(c, env);
  apply_flags(c, args, &wants_help);
  tidy(c.allowed_origins);
  tidy(c.allowed_devices);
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
       "(log-format = text) or with underscores (log_format = text); a # starts a comment.\n"
       "Precedence: flag > environment > file > default.\n\n";
  for (const ConfigKey& k : config_keys()) {
    const std::string flag = dashed(k.name);
    o << "  --" << flag << "  (env " << env_name(flag) << ", file " << flag
      << ", default: " << (k.default_text.empty() ? "\"\"" : k.default_text) << ")\n      " << k.help << "\n";
  }
  o << "  --config FILE\n      read keys from FILE (`key = value` lines, # comments)\n";
  return o.str();
}

}  // namespace reach::service
