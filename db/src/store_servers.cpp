// Several servers on one database: their rows and heartbeats, and the recovery of what a
// server left running when it crashed, at its restart or by a surviving server.
#include "store_impl.hpp"

namespace reach::db {

namespace {

const Columns<Server> server_columns = {{"id", &Server::id},
                                        {"public_url", &Server::public_url},
                                        {"started_utc", &Server::started_utc},
                                        {"heartbeat_utc", &Server::heartbeat_utc}};

// A server's owner condition: rows this server owns, ownerless rows (written without a server
// id, or before there were several), and rows of a server that no longer has a row.
constexpr const char* kOwnedAtOpen =
    "(owner = ?9 OR owner IS NULL OR NOT EXISTS (SELECT 1 FROM servers WHERE servers.id = owner))";

}  // namespace

Recovery Store::Impl::end_left_running(const std::string& owned, const std::optional<std::string>& owner,
                                       const nlohmann::json& err) {
  Recovery r;
  const std::string now = utc_now();
  const std::string and_owned = owned.empty() ? "" : " AND " + owned;
  auto with_owner = [&](Use u) {
    if (owner) u->bind(9, *owner);
    return u;
  };
  // Step t_s is trial time; the trial's times are session time.
  with_owner(q("UPDATE trials SET status = 'aborted', end_t_s = start_t_s + COALESCE("
               " (SELECT t_s FROM steps WHERE steps.trial_id = trials.id ORDER BY k DESC LIMIT 1), 0)"
               " WHERE status = 'running'" +
                   (owned.empty() ? std::string() : " AND session_id IN (SELECT id FROM sessions WHERE " + owned + ")"),
               "recover_trials"))
      ->run();
  r.trials_aborted = static_cast<int>(changes());
  with_owner(q("UPDATE sessions SET state = 'aborted', ended_utc = ?1, error = COALESCE(error, ?2)"
               " WHERE (state IN ('running', 'paused') OR (state = 'created' AND started_utc IS NOT NULL))" + and_owned,
               "recover_sessions"))
      ->bind(1, now).bind(2, err).run();
  r.sessions_aborted = static_cast<int>(changes());
  with_owner(q("UPDATE calibrations SET status = 'failed', finished_utc = ?1, error = ?2 WHERE status = 'running'" + and_owned,
               "recover_calibrations"))
      ->bind(1, now).bind(2, err).run();
  r.calibrations_failed = static_cast<int>(changes());
  with_owner(q("UPDATE experiments SET status = 'failed', finished_utc = ?1, error = ?2 WHERE status = 'running'" + and_owned,
               "recover_experiments"))
      ->bind(1, now).bind(2, err).run();
  r.experiments_failed = static_cast<int>(changes());
  return r;
}

void Store::Impl::recover_at_open() {
  // What a crash (or kill) left running cannot be resumed: mark it, keep its data.
  Tx tx(*this, "recover");
  const nlohmann::json err = {{"code", "server.restarted"},
                              {"message", "the server stopped while this ran; it was ended at the restart"}};
  const bool shared = !server_id.empty();
  static_cast<Recovery&>(report) = end_left_running(shared ? kOwnedAtOpen : "", shared ? std::optional(server_id) : std::nullopt, err);
  tx.commit();
  latencies_s.clear();
}

void Store::register_server(const std::string& public_url) {
  if (impl_->server_id.empty()) throw DbError("sql", "register_server: the store was opened without a server id");
  impl_->write("register_server", [&] {
    const std::string now = utc_now();
    impl_->q("DELETE FROM servers WHERE id = ?1", "register_server")->bind(1, impl_->server_id).run();
    // The id is the server's, not the database's: every column is inserted.
    auto u = impl_->q(detail::insert_sql("servers", server_columns, 0, false), "register_server");
    detail::bind_row(*u, server_columns, Server{impl_->server_id, public_url, now, now}, 0);
    u->run();
  });
}

bool Store::heartbeat() {
  if (impl_->server_id.empty()) throw DbError("sql", "heartbeat: the store was opened without a server id");
  return impl_->write("heartbeat", [&] {
    impl_->q("UPDATE servers SET heartbeat_utc = ?2 WHERE id = ?1", "heartbeat")->bind(1, impl_->server_id).bind(2, utc_now()).run();
    return impl_->changes() == 1;
  });
}

void Store::unregister_server() {
  if (impl_->server_id.empty()) return;
  impl_->write("unregister_server", [&] {
    impl_->q("DELETE FROM servers WHERE id = ?1", "unregister_server")->bind(1, impl_->server_id).run();
  });
}

std::vector<Server> Store::servers() {
  return impl_->read([&] { return impl_->all(impl_->q(detail::select_sql(server_columns, "servers", "ORDER BY id"), "servers"), server_columns); });
}

std::optional<Server> Store::server(const std::string& id) {
  return impl_->read([&] {
    auto u = impl_->q(detail::select_sql(server_columns, "servers", "WHERE id = ?1"), "server");
    u->bind(1, id);
    return impl_->one(std::move(u), server_columns);
  });
}

std::vector<SilentServer> Store::recover_silent_servers(std::chrono::milliseconds silent) {
  const std::string before = detail::utc_text(std::chrono::system_clock::now() - silent);
  std::vector<Server> candidates = impl_->read([&] {
    auto u = impl_->q(detail::select_sql(server_columns, "servers", "WHERE heartbeat_utc < ?1 AND id <> ?2 ORDER BY id"),
                      "silent_servers");
    u->bind(1, before).bind(2, impl_->server_id);
    return impl_->all(std::move(u), server_columns);
  });
  std::vector<SilentServer> out;
  for (const Server& s : candidates) {
    auto recovered = impl_->write("recover_silent_server", [&]() -> std::optional<Recovery> {
      // Whoever deletes the row recovers the server: another sweep that got there first
      // leaves nothing to delete (PostgreSQL waits for its commit, then finds the row gone).
      impl_->q("DELETE FROM servers WHERE id = ?1 AND heartbeat_utc < ?2", "recover_silent_server")
          ->bind(1, s.id).bind(2, before).run();
      if (impl_->changes() != 1) return std::nullopt;
      const nlohmann::json err = {
          {"code", "server.lost"},
          {"message", "server " + s.id + " stopped heartbeating at " + s.heartbeat_utc + " while this ran; " +
                          (impl_->server_id.empty() ? std::string("another server") : "server " + impl_->server_id) +
                          " ended it"}};
      return impl_->end_left_running("owner = ?9", s.id, err);
    });
    if (recovered) out.push_back({s, *recovered});
  }
  return out;
}

}  // namespace reach::db
