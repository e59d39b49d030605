#pragma once
// `reach serve` configuration: every key has a name, a default, an environment variable
// (REACH_<NAME upper-case>) and a help line. Precedence: command-line flags > environment >
// config file (--config) > defaults. Unknown keys anywhere are an error naming the key and
// where it came from.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace reach::service {

struct ServeConfig {
  std::string bind = "127.0.0.1";
  std::uint16_t port = 8080;              // 0: a free port, printed at start
  std::string db = "var/reach.db";        // an SQLite file, or a postgresql:// (postgres://) URL
  std::string var;                        // empty: the database file's directory ("var" for a URL)
  std::string web_root;                   // empty: the web client of the build (if any)
  int io_threads = 1;
  int worker_threads = 2;
  std::string log_format = "auto";        // auto | json | text (auto: text on a terminal)
  std::string log_level = "info";         // debug | info | warning | error
  std::vector<std::string> allowed_origins;  // extra WebSocket origins besides the server's own
  bool metrics_public = false;            // /metrics without a token
  std::int64_t max_body_kib = 1024;       // JSON request bodies
  std::int64_t max_upload_mib = 512;      // recording uploads
  int max_live_sessions = 32;
  int fast_session_threads = 1;           // fast sessions computing at once (the rest queue fairly)
  int ws_send_queue = 256;
  double ws_idle_timeout_s = 30.0;
  int auth_failures_per_minute = 20;      // per client address; beyond: 429
  double stimulus_timeout_s = 5.0;        // a realtime session whose stimulus page reported frames
                                          // and then fell silent this long pauses (0: never)
  double operator_absent_s = 60.0;        // > 0: a realtime session pauses when no operator has
                                          // been connected for this long (0: never)
  std::string ur_host;                    // the real UR's address for robot "ur" (empty: refused)
  std::vector<std::string> allowed_devices;  // eegdev plugins sessions may open (empty: none)
  double max_recordings_gib = 50.0;       // disk the kept recordings may use; reached: nothing new starts (0: no cap)
  std::string server_id;                  // this server among those sharing the database (empty: var/server.id)
  std::string public_url;                 // where clients reach this server (empty: http://<host>:<port>)

  std::string var_dir() const { return var_dir_for(db, var); }

  // Where a server on store `db` keeps its files: `var` when given, else the SQLite file's
  // directory, or "var" for a database server (a URL). reach export finds them the same way.
  static std::string var_dir_for(const std::string& db, const std::string& var);
};

struct ConfigKey {
  std::string name;         // e.g. "port"; flag --port, env REACH_PORT
  std::string default_text;
  std::string help;
};
const std::vector<ConfigKey>& config_keys();

// Parses args (the words after `serve`), env (normally the process environment) and, when
// --config FILE is among args, the file (lines `key = value`, # comments, values optionally
// in double quotes). Throws reach::InvalidArgument naming the flag, variable or file:line.
// Sets help = true for --help (the caller prints usage()).
ServeConfig load_config(const std::vector<std::string>& args, const std::map<std::string, std::string>& env,
                        bool* help = nullptr);
std::map<std::string, std::string> process_environment();  // REACH_* only
std::string usage();  // every key with its flag, variable, default and help

}  // namespace reach::service
