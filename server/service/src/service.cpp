#include "reach/service/service.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "reach/service/recordings.hpp"
#include "service_impl.hpp"

#ifndef REACH_WEB_DIST
#define REACH_WEB_DIST ""
#endif

namespace reach::service {

using nlohmann::json;
namespace fs = std::filesystem;

std::string default_web_root() {
  // The build's web client, else an installed one (<prefix>/share/reach/web beside bin/reach).
  const std::string dist = REACH_WEB_DIST;
  std::error_code ec;
  if (!dist.empty() && fs::exists(fs::path(dist) / "index.html", ec)) return dist;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = exe.parent_path().parent_path() / "share" / "reach" / "web";
    if (fs::exists(installed / "index.html", ec)) return installed.string();
  }
  return "";
}

std::optional<std::string> bearer(const net::Request& r) {
  const auto h = r.header("authorization");
  if (!h) return std::nullopt;
  const std::string& v = *h;
  if (v.size() > 7 && (v.rfind("Bearer ", 0) == 0 || v.rfind("bearer ", 0) == 0)) return v.substr(7);
  return std::string();  // present but not a bearer token
}

std::string client_address(const net::Request& r) {
  const auto colon = r.remote.rfind(':');
  return colon == std::string::npos ? r.remote : r.remote.substr(0, colon);
}

std::pair<std::string, bool> ws_credentials(const net::Request& r) {
  std::string token;
  bool offered_v1 = false;
  if (auto it = r.query.find("token"); it != r.query.end()) token = it->second;
  if (auto proto = r.header("sec-websocket-protocol")) {
    std::stringstream ss(*proto);
    for (std::string item; std::getline(ss, item, ',');) {
      const auto b = item.find_first_not_of(' ');
      item = b == std::string::npos ? "" : item.substr(b);
      while (!item.empty() && item.back() == ' ') item.pop_back();
      if (item == "reach.v1") offered_v1 = true;
      else if (item.rfind("bearer.", 0) == 0) token = item.substr(7);
    }
  }
  return {token, offered_v1};
}

net::Response created_response(int status, const json& body, const std::string& base) {
  net::Response r = json_response(status, body);
  r.headers.push_back({"Location", base + "/" + std::to_string(body.at("id").get<std::int64_t>())});
  return r;
}

net::Handler Service::Impl::guarded(Access access, std::function<net::Response(const net::Request&, const Principal&)> h) {
  return [this, access, h = std::move(h)](const net::Request& r) -> net::Response {
    try {
      Principal p;
      if (access != Access::none) {
        // Failed authentications are limited per address: past the limit, a wrong token gets
        // 429 (without a verdict) for a minute; a valid token still passes.
        const std::string who = client_address(r);
        const auto tok = bearer(r);
        if (!tok) {
          ++*auth_failures;
          auto resp = net::error_response(401, "auth.missing_token", "this route needs an Authorization: Bearer token");
          resp.headers.push_back({"WWW-Authenticate", "Bearer"});
          return resp;
        }
        const auto principal = auth->verify(*tok);
        if (!principal) {
          ++*auth_failures;
          if (limiter->blocked(who)) {
            auto resp = net::error_response(429, "auth.rate_limited", "too many failed authentications from " + who + "; wait a minute");
            resp.headers.push_back({"Retry-After", "60"});
            return resp;
          }
          limiter->failed(who);
          auto resp = net::error_response(401, "auth.invalid_token", "the token is not valid (unknown, revoked or malformed)");
          resp.headers.push_back({"WWW-Authenticate", "Bearer error=\"invalid_token\""});
          return resp;
        }
        p = *principal;
        if ((access == Access::write && !p.can_write()) || (access == Access::admin && !p.is_admin()) ||
            (access == Access::monitor && p.role != "admin" && p.role != "supervisor"))
          return net::error_response(403, "auth.forbidden",
                                     "role " + p.role + " may not " + r.method + " " + r.path);
      }
      return h(r, p);
    } catch (const std::exception& e) {
      const WireError w = to_wire(e);
      if (w.internal) log.error("server.internal", {{"path", r.path}, {"code", w.code}, {"error", e.what()}});
      return error_response(w);
    }
  };
}

void Service::Impl::route(const std::string& method, const std::string& pattern, Access access,
                         std::function<net::Response(const net::Request&, const Principal&)> h,
                         std::vector<std::string> query, std::optional<net::RouteOptions> options) {
  net::RouteOptions opt = options.value_or(net::RouteOptions{});
  if (!options) opt.max_body_bytes = config.max_body_kib * 1024;
  auto checked = [h = std::move(h), query = std::move(query)](const net::Request& r, const Principal& p) {
    for (const auto& [name, value] : r.query)
      if (std::find(query.begin(), query.end(), name) == query.end())
        throw ApiError(400, "request.unknown_field", "'" + name + "' is not a query parameter of " + r.path, name);
    return h(r, p);
  };
  server->route(method, pattern, guarded(access, std::move(checked)), opt);
}

db::Subject Service::Impl::require_subject(std::int64_t id) {
  auto s = store->subject(id);
  if (!s) throw not_found("subject", id);
  return *s;
}

void Service::Impl::add_routes() {
  const std::string api = "/api/v1";
  add_account_routes(api);
  add_subject_routes(api);
  add_recording_routes(api);
  add_model_routes(api);
  add_session_routes(api);
  add_result_routes(api);
  // Prometheus.
  route("GET", "/metrics", config.metrics_public ? Access::none : Access::monitor, [this](const net::Request&, const Principal&) {
    for (double s : store->take_write_latencies_s()) ctx.db_write_latency->observe(s);
    net::Response resp;
    resp.content_type = "text/plain; version=0.0.4; charset=utf-8";
    resp.body = metrics.render();
    return resp;
  });
}

Service::Service(ServeConfig config, Logger& log) : impl_(std::make_unique<Impl>(std::move(config), log)) {}
Service::~Service() { shutdown(); }

void Service::start() {
  auto& m = *impl_;
  const fs::path var = m.config.var_dir();
  fs::create_directories(var);
  const std::string server_id = resolve_server_id(m.config, var);
  db::StoreOptions store_options;
  store_options.server_id = server_id;
  m.store = db::Store::open(m.config.db, store_options);
  const auto& rep = m.store->open_report();
  m.log.info("db.opened", {{"path", db::redacted_target(m.config.db)},
                           {"server_id", server_id},
                           {"schema_version", rep.schema_version},
                           {"migrated_from", rep.schema_version_before},
                           {"trials_aborted", rep.trials_aborted},
                           {"sessions_aborted", rep.sessions_aborted},
                           {"calibrations_failed", rep.calibrations_failed}});
  m.writer = std::make_unique<db::StepWriter>(*m.store, db::WriterParams{}, [&m](const db::DbError& e) {
    m.log.error("db.write_failed", {{"error", e.what()}, {"code", e.code()}});
    // Fail safe: nothing runs on while its data cannot be kept (the batch is retried meanwhile).
    if (auto* sessions = m.sessions_ptr.load()) sessions->on_store_failure(e.code(), e.what());
  });
  m.auth = std::make_unique<TokenAuth>(*m.store);
  m.limiter = std::make_unique<FailureLimiter>(m.config.auth_failures_per_minute);
  // One admin token for the database, made by the first server to start on it.
  if (const auto created = m.auth->create_admin_if_none("created at first start")) {
    m.admin_token = created->token;
    const fs::path file = var / "admin.token";
    {
      std::ofstream out(file, std::ios::trunc);
      out << created->token << "\n";
    }
    ::chmod(file.c_str(), S_IRUSR | S_IWUSR);
    m.log.info("auth.admin_token_created", {{"file", file.string()}});
  }

  net::ServerConfig sc;
  sc.bind_address = m.config.bind;
  sc.port = m.config.port;
  sc.n_io_threads = m.config.io_threads;
  sc.n_worker_threads = m.config.worker_threads;
  sc.limits.allowed_origins = m.config.allowed_origins;
  sc.limits.ws_send_queue = m.config.ws_send_queue;
  sc.limits.ws_idle_timeout_s = m.config.ws_idle_timeout_s;
  // The network layer's messages join the service's log, at their level.
  sc.log = [&log = m.log](const std::string& level, const std::string& event, const std::string& message) {
    const json fields = {{"message", message}};
    if (level == "error") log.error(event, fields);
    else if (level == "warning") log.warning(event, fields);
    else if (level == "debug") log.debug(event, fields);
    else log.info(event, fields);
  };
  m.server = std::make_unique<net::Server>(sc);

  m.ctx.config = m.config;
  m.ctx.var_dir = var;
  m.ctx.server_id = server_id;
  m.ctx.store = m.store.get();
  m.ctx.writer = m.writer.get();
  m.ctx.server = m.server.get();
  m.ctx.metrics = &m.metrics;
  m.ctx.log = &m.log;
  m.ctx.stream = &m.stream;
  // Recordings a crash left as they were being written are made readable before anything runs.
  if (const int n = recover_recordings(m.ctx)) m.log.warning("recordings.recovered", {{"count", n}});
  m.ctx.decode_latency = &m.metrics.histogram("reach_decode_step_seconds", "Wall time of one decision step (decode + velocity law)", log_buckets(1e-5, 1.0, 20));
  m.ctx.realtime_decode_latency = &m.metrics.histogram("reach_realtime_decode_step_seconds",
                                                       "Wall time of one decision step of a realtime session", log_buckets(1e-5, 1.0, 20));
  m.ctx.step_jitter = &m.metrics.histogram("reach_realtime_step_jitter_seconds",
                                           "Realtime sessions: |wall time between two decision steps - 0.5 s|", log_buckets(1e-5, 1.0, 20));
  m.ctx.db_write_latency = &m.metrics.histogram("reach_db_write_seconds", "Wall time of one database write transaction", latency_buckets_s());
  m.ctx.steps_total = &m.metrics.counter("reach_steps_total", "Decision steps taken by all sessions");
  m.ctx.trials_total = &m.metrics.counter("reach_trials_total", "Trials ended (hit, failed or aborted)");
  m.ctx.alerts_total = &m.metrics.counter("reach_alerts_total", "Alerts raised by sessions");
  m.auth_failures = &m.metrics.counter("reach_auth_failures_total", "Requests refused for a missing or invalid token");
  m.sessions = std::make_unique<SessionManager>(m.ctx);
  m.sessions_ptr = m.sessions.get();
  m.calibrations = std::make_unique<CalibrationManager>(m.ctx);
  m.experiments = std::make_unique<ExperimentManager>(m.ctx);
  auto* server = m.server.get();
  auto* sessions = m.sessions.get();
  auto* calibrations = m.calibrations.get();
  auto* writer = m.writer.get();
  m.metrics.gauge_fn("reach_sessions_live", "Sessions created, running or paused", [sessions] { return sessions->live_count(); });
  m.metrics.gauge_fn("reach_sessions_in_memory", "Sessions held in memory (live, or finished and not yet reaped)",
                     [sessions] { return sessions->in_memory_count(); });
  m.metrics.gauge_fn("reach_calibrations_running", "Calibration jobs running", [calibrations] { return calibrations->running(); });
  m.metrics.gauge_fn("reach_ws_clients", "WebSocket connections open", [server] { return static_cast<double>(server->stats().ws_connections); });
  m.metrics.gauge_fn("reach_http_connections", "HTTP connections open", [server] { return static_cast<double>(server->stats().http_connections); });
  m.metrics.gauge_fn("reach_http_requests_total", "HTTP requests served", [server] { return static_cast<double>(server->stats().requests_total); }, true);
  m.metrics.gauge_fn("reach_ws_messages_sent_total", "WebSocket messages sent", [server] { return static_cast<double>(server->stats().ws_messages_sent); }, true);
  m.metrics.gauge_fn("reach_ws_frames_dropped_total", "State/arm frames dropped for slow WebSocket clients", [server] { return static_cast<double>(server->stats().ws_messages_dropped); }, true);
  m.metrics.gauge_fn("reach_ws_slow_closed_total", "WebSocket clients closed for falling behind", [server] { return static_cast<double>(server->stats().ws_slow_closed); }, true);
  m.metrics.gauge_fn("reach_db_pending_records", "Steps and events waiting for the database writer", [writer] { return static_cast<double>(writer->pending()); });
  m.metrics.gauge_fn("reach_db_dropped_records_total", "Steps and events dropped because the writer queue was full", [writer] { return static_cast<double>(writer->dropped()); }, true);

  m.add_routes();
  m.add_websockets();
  std::string web = m.config.web_root.empty() ? default_web_root() : m.config.web_root;
  if (!web.empty()) m.server->static_files("/", web, "index.html", {"/api/", "/ws/", "/metrics"});
  m.server->start();
  m.started = true;
  m.cluster = std::make_unique<Cluster>(m.ctx, *m.auth, [&m](const std::string& message) {
    if (auto* sessions = m.sessions_ptr.load()) sessions->pause_running("server.declared_dead", message);
  });
  m.cluster->start(resolve_public_url(m.config, m.server->port()));
  if (m.config.bind != "127.0.0.1" && m.config.bind != "::1" && m.config.bind != "localhost")
    m.log.warning("server.exposed", {{"bind", m.config.bind},
                                     {"message", "listening beyond loopback without TLS: put a TLS-terminating proxy in front (see docker-compose.yml)"}});
  m.log.info("server.started", {{"bind", m.config.bind}, {"port", m.server->port()}, {"web_root", web},
                                {"version", REACH_VERSION}});
  m.writer->enqueue(db::Event{0, std::nullopt, "info", "server.started", "listening on " + m.config.bind + ":" + std::to_string(m.server->port()),
                              json::object(), ""});
}

std::uint16_t Service::port() const { return impl_->server ? impl_->server->port() : 0; }
const std::optional<std::string>& Service::created_admin_token() const { return impl_->admin_token; }
const db::OpenReport& Service::open_report() const { return impl_->store->open_report(); }

void Service::shutdown() {
  auto& m = *impl_;
  if (!m.started || m.stopped) return;
  m.stopped = true;
  m.log.info("server.stopping");
  m.sessions_ptr = nullptr;
  if (m.sessions) m.sessions->shutdown();          // arms stopped, running trials aborted
  if (m.calibrations) m.calibrations->shutdown();  // running jobs end failed (server.shutdown)
  if (m.experiments) m.experiments->shutdown();    // stops after the running subject
  if (m.cluster) m.cluster->stop();                // its work ended: the row goes
  if (m.server) m.server->stop();
  if (m.writer) {
    m.writer->enqueue(db::Event{0, std::nullopt, "info", "server.stopped", "shut down cleanly", json::object(), ""});
    m.writer->flush();
  }
  m.sessions.reset();
  m.calibrations.reset();
  m.experiments.reset();
  m.cluster.reset();
  m.writer.reset();
  m.log.info("server.stopped");
}

}  // namespace reach::service
