#pragma once
// A PostgreSQL server of this process's own, started and stopped with pg_test_server.sh (its
// watchdog stops it if the process dies first), and the state file that script writes.
// Header-only, without GoogleTest, so that benchmarks use it too.
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <system_error>

namespace reach::testing {

// The value of "key=value" in a state file of pg_test_server.sh ("" when absent).
inline std::string pg_state_value(const std::filesystem::path& file, const std::string& key) {
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(key + "=", 0) == 0) return line.substr(key.size() + 1);
  return {};
}

class PgTestServer {
public:
  // durable: the server's own defaults (fsync on) instead of the tests' fast settings.
  explicit PgTestServer(bool durable = false) {
    std::string tmpl = (std::filesystem::temp_directory_path() / "reach_pg_state_XXXXXX").string();
    if (mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    dir_ = tmpl;
    const std::string cmd = std::string(durable ? "REACH_PG_DURABLE=1 " : "") + "bash '" + script() + "' start '" +
                            state().string() + "' " + std::to_string(getpid()) + " >'" + (dir_ / "log").string() +
                            "' 2>&1";
    const int rc = std::system(cmd.c_str());
    url_ = pg_state_value(state(), "url");
    if (rc != 0 || url_.empty()) {
      error_ = pg_state_value(state(), "error");
      if (error_.empty()) error_ = "`" + cmd + "` exited with status " + std::to_string(rc);
      url_.clear();
    }
  }
  ~PgTestServer() {
    if (!url_.empty()) std::system(("bash '" + script() + "' stop '" + state().string() + "' >/dev/null 2>&1").c_str());
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  PgTestServer(const PgTestServer&) = delete;
  PgTestServer& operator=(const PgTestServer&) = delete;

  const std::string& url() const { return url_; }      // "" when it did not start
  const std::string& error() const { return error_; }  // why it did not

private:
  static std::string script() { return std::string(REACH_SOURCE_DIR) + "/tests/support/pg_test_server.sh"; }
  std::filesystem::path state() const { return dir_ / "state"; }
  std::filesystem::path dir_;
  std::string url_, error_;
};

}  // namespace reach::testing
