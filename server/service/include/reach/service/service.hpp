#pragma once
// The service `reach serve` runs: the store, the tokens, the REST routes, the WebSockets, the
// live sessions and calibration jobs, and /metrics. start() opens everything; shutdown() stops
// every arm, ends running trials as aborted, flushes the store and closes the server.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "reach/db/store.hpp"
#include "reach/service/config.hpp"
#include "reach/service/log.hpp"

namespace reach::service {

class Service {
public:
  Service(ServeConfig config, Logger& log);
  ~Service();
  Service(const Service&) = delete;
  Service& operator=(const Service&) = delete;

  // Opens (and migrates) the database, creates the first admin token when there is none
  // (written to <var>/admin.token, mode 0600), binds and starts serving.
  void start();
  std::uint16_t port() const;
  // The admin token created by this start (nullopt when one existed already).
  const std::optional<std::string>& created_admin_token() const;
  const db::OpenReport& open_report() const;
  void shutdown();  // idempotent

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Where the build put the web client (web/dist), or "" when it was not built.
std::string default_web_root();

}  // namespace reach::service
