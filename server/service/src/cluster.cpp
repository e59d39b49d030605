#include "cluster.hpp"

#include <unistd.h>

#include <fstream>
#include <random>

#include "reach/core/errors.hpp"

namespace reach::service {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

std::string host_name() {
  char buf[256] = {};
  if (::gethostname(buf, sizeof buf - 1) != 0 || buf[0] == '\0') return "localhost";
  return buf;
}

void require_printable_id(const std::string& id, const std::string& where) {
  bool ok = !id.empty() && id.size() <= 200;
  for (unsigned char c : id) ok = ok && c > 0x20 && c < 0x7f;
  if (!ok) throw InvalidArgument("server_id", "'" + id + "' (" + where + ")", "1 to 200 printable ASCII characters without spaces");
}

}  // namespace

std::string resolve_server_id(const ServeConfig& config, const fs::path& var_dir) {
  if (!config.server_id.empty()) {
    require_printable_id(config.server_id, "server_id");
    return config.server_id;
  }
  const fs::path file = var_dir / "server.id";
  std::string id;
  if (std::ifstream in(file); in && std::getline(in, id)) {
    require_printable_id(id, file.string());
    return id;
  }
  std::random_device rd;
  char suffix[8];
  std::snprintf(suffix, sizeof suffix, "%06x", static_cast<unsigned>(rd() & 0xffffffu));
  id = host_name() + "-" + suffix;
  std::ofstream out(file, std::ios::trunc);
  out << id << "\n";
  if (!out) throw Error("server.var_unwritable", "cannot write the server id to " + file.string());
  return id;
}

std::string resolve_public_url(const ServeConfig& config, std::uint16_t port) {
  if (!config.public_url.empty()) return config.public_url;
  std::string host = config.bind;
  if (host == "0.0.0.0" || host == "::" || host.empty()) host = host_name();
  else if (host.find(':') != std::string::npos) host = "[" + host + "]";
  return "http://" + host + ":" + std::to_string(port);
}

ApiError elsewhere(db::Store& store, const std::string& code, const std::string& what, const std::string& owner,
                   const std::string& hint, const std::string& field) {
  const auto row = store.server(owner);
  const json url = row ? json(row->public_url) : json(nullptr);
  return ApiError(409, code,
                  what + " server " + owner + (row ? " at " + row->public_url : std::string(" (not heartbeating now)")) +
                      ": " + hint,
                  field)
      .with("owner", {{"server_id", owner}, {"url", url}});
}

Cluster::Cluster(ServiceContext& ctx, TokenAuth& auth, std::function<void(const std::string&)> on_lost)
    : ctx_(ctx), auth_(auth), on_lost_(std::move(on_lost)) {}

Cluster::~Cluster() { stop(); }

void Cluster::start(const std::string& public_url) {
  public_url_ = public_url;
  ctx_.store->register_server(public_url_);
  ctx_.log->info("cluster.registered", {{"server_id", ctx_.server_id}, {"public_url", public_url_}});
  sweep();
  thread_ = std::thread([this] { run(); });
}

void Cluster::stop() {
  {
    std::lock_guard lk(mu_);
    if (stopping_) return;
    stopping_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  try {
    ctx_.store->unregister_server();
  } catch (const std::exception& e) {
    ctx_.log->warning("cluster.unregister_failed", {{"error", e.what()}});
  }
}

void Cluster::run() {
  std::unique_lock lk(mu_);
  while (!cv_.wait_for(lk, kHeartbeatPeriod, [this] { return stopping_; })) {
    lk.unlock();
    beat();
    lk.lock();
  }
}

void Cluster::beat() {
  try {
    if (!ctx_.store->heartbeat()) {
      // Declared dead while it could not reach the database: the store has ended its sessions.
      const std::string msg = "another server declared this one dead (its heartbeats did not reach the database) and "
                              "ended its sessions: running sessions here are paused, arms stopped";
      ctx_.log->error("cluster.declared_dead", {{"server_id", ctx_.server_id}});
      on_lost_(msg);
      ctx_.store->register_server(public_url_);
    }
    if (store_away_) {
      // After an outage every server's last heartbeat is old: give the others a silent period
      // to beat again before judging them, or the first one back would declare all dead.
      ctx_.log->info("cluster.heartbeat_restored", {{"server_id", ctx_.server_id}});
      sweep_after_ = std::chrono::steady_clock::now() + kSilentAfter;
    }
    store_away_ = false;
    auth_.refresh();
    if (std::chrono::steady_clock::now() >= sweep_after_) sweep();
  } catch (const std::exception& e) {
    if (!store_away_) ctx_.log->warning("cluster.heartbeat_failed", {{"server_id", ctx_.server_id}, {"error", e.what()}});
    store_away_ = true;
  }
}

void Cluster::sweep() {
  for (const auto& lost : ctx_.store->recover_silent_servers(kSilentAfter)) {
    const auto& r = lost.recovered;
    const json fields = {{"server_id", lost.server.id},
                         {"last_heartbeat_utc", lost.server.heartbeat_utc},
                         {"trials_aborted", r.trials_aborted},
                         {"sessions_aborted", r.sessions_aborted},
                         {"calibrations_failed", r.calibrations_failed},
                         {"experiments_failed", r.experiments_failed}};
    ctx_.log->warning("cluster.server_recovered", fields);
    ctx_.writer->enqueue(db::Event{0, std::nullopt, "warning", "server.lost",
                                   "server " + lost.server.id + " fell silent; its running work was ended by " + ctx_.server_id,
                                   fields, ""});
  }
}

}  // namespace reach::service
