#pragma once
// The service's insides, shared by service.cpp (start, stop, the REST edge) and the files that
// add its routes (routes_<resource>.cpp, websockets.cpp). Private to reach_service.
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "reach/db/store.hpp"
#include "reach/db/writer.hpp"
#include "reach/net/server.hpp"
#include "reach/service/api_util.hpp"
#include "reach/service/auth.hpp"
#include "reach/service/calibrations.hpp"
#include "reach/service/config.hpp"
#include "reach/service/context.hpp"
#include "reach/service/experiments.hpp"
#include "reach/service/log.hpp"
#include "reach/service/metrics.hpp"
#include "reach/service/service.hpp"
#include "reach/service/sessions.hpp"
#include "reach/service/stream_input.hpp"
#include "cluster.hpp"

#ifndef REACH_VERSION
#define REACH_VERSION "0.0.0"
#endif

namespace reach::service {

enum class Access { none, read, write, admin, monitor };  // monitor: admin or supervisor

// The bearer token of a request (nullopt: no Authorization header; "": not a bearer token).
std::optional<std::string> bearer(const net::Request& r);
std::string client_address(const net::Request& r);  // the peer's address without its port
// A WebSocket's token (?token= or the subprotocol "bearer.<token>") and whether the client
// offered the "reach.v1" subprotocol.
std::pair<std::string, bool> ws_credentials(const net::Request& r);
// A 201/202 answer with the Location of what it made (body["id"] under base).
net::Response created_response(int status, const nlohmann::json& body, const std::string& base);

struct Service::Impl {
  ServeConfig config;
  Logger& log;
  std::unique_ptr<db::Store> store;
  std::unique_ptr<db::StepWriter> writer;
  std::unique_ptr<TokenAuth> auth;
  std::unique_ptr<FailureLimiter> limiter;
  Metrics metrics;
  std::unique_ptr<net::Server> server;
  StreamHub stream;
  ServiceContext ctx;
  std::unique_ptr<SessionManager> sessions;
  std::atomic<SessionManager*> sessions_ptr{nullptr};  // for the writer thread's callback
  std::unique_ptr<CalibrationManager> calibrations;
  std::unique_ptr<ExperimentManager> experiments;
  std::unique_ptr<Cluster> cluster;
  std::optional<std::string> admin_token;
  std::atomic<std::int64_t>* auth_failures = nullptr;
  bool started = false, stopped = false;

  Impl(ServeConfig c, Logger& l) : config(std::move(c)), log(l) {}

  // The REST edge: the token checked for the route's access, every error answered through
  // to_wire (internal ones logged).
  net::Handler guarded(Access access, std::function<net::Response(const net::Request&, const Principal&)> h);
  // query: the query parameters the route takes; any other is 400 request.unknown_field.
  // Without options a route takes JSON bodies up to max_body_kib; a route that passes its own
  // (the uploads) keeps the limit it set.
  void route(const std::string& method, const std::string& pattern, Access access,
             std::function<net::Response(const net::Request&, const Principal&)> h,
             std::vector<std::string> query = {}, std::optional<net::RouteOptions> options = std::nullopt);

  db::Subject require_subject(std::int64_t id);  // 404 subject.not_found

  // The routes by resource, each in its routes_<resource>.cpp; api is "/api/v1".
  void add_routes();
  void add_account_routes(const std::string& api);
  void add_subject_routes(const std::string& api);
  void add_recording_routes(const std::string& api);
  void add_model_routes(const std::string& api);
  void add_session_routes(const std::string& api);
  void add_result_routes(const std::string& api);
  void add_websockets();
};

}  // namespace reach::service
