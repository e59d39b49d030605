#pragma once
// This server among the servers that share one database: its id, its row and the heartbeat
// it writes, and the sweep that ends the work of a server that fell silent. Private to
// reach_service.
#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

#include "reach/service/api_util.hpp"
#include "reach/service/auth.hpp"
#include "reach/service/config.hpp"
#include "reach/service/context.hpp"

namespace reach::service {

// The server's id: config.server_id, else the one kept in <var>/server.id, else a new one
// (<host name>-<6 hex digits>) written there, so a restart keeps its id and ends its own work.
// Throws InvalidArgument("server_id") for an empty or unprintable id.
std::string resolve_server_id(const ServeConfig& config, const std::filesystem::path& var_dir);
// config.public_url, else http://<bind address, or the host name when bound to all>:<port>.
std::string resolve_public_url(const ServeConfig& config, std::uint16_t port);

// The 409 for what another server runs or keeps: code (session.elsewhere, ...), the message
// "<what> <verb> server <owner> at <its public URL>: <hint>", and error.owner = {server_id, url}
// (url null once the owner no longer heartbeats).
ApiError elsewhere(db::Store& store, const std::string& code, const std::string& what, const std::string& owner,
                   const std::string& hint, const std::string& field = "");

class Cluster {
public:
  static constexpr std::chrono::seconds kHeartbeatPeriod{2};
  // A server this long without a heartbeat (five missed) is dead: with a sweep every period,
  // its work ends within 12 s of its last heartbeat.
  static constexpr std::chrono::seconds kSilentAfter{10};

  // on_lost: another server declared this one dead (its heartbeats did not reach the database)
  // and ended its sessions in the store; the running ones here must stop moving.
  Cluster(ServiceContext& ctx, TokenAuth& auth, std::function<void(const std::string& message)> on_lost);
  ~Cluster();
  Cluster(const Cluster&) = delete;
  Cluster& operator=(const Cluster&) = delete;

  // Writes the server's row, ends what silent servers left, then beats on a thread of its own.
  void start(const std::string& public_url);
  // Stops beating and removes the row (the server's own work is ended by its shutdown).
  void stop();

private:
  void run();
  void beat();
  void sweep();

  ServiceContext& ctx_;
  TokenAuth& auth_;
  std::function<void(const std::string&)> on_lost_;
  std::string public_url_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool stopping_ = false;
  bool store_away_ = false;  // the last beat failed: said once, and again when it is back
  std::chrono::steady_clock::time_point sweep_after_{};  // no sweep before (set when the store is back)
  std::thread thread_;
};

}  // namespace reach::service
