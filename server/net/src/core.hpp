#pragma once
// The state the listener, the sessions and the Server share: the configuration, the route
// table, the two execution contexts, the counters, the session registry and the log. Every
// session holds a shared_ptr to it, so it outlives them all, including a WsConnection the
// application keeps past stop().
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include <boost/asio/io_context.hpp>
#include <boost/asio/thread_pool.hpp>
#include <boost/beast/core/error.hpp>

#include "reach/net/server.hpp"
#include "registry.hpp"
#include "router.hpp"

namespace reach::net::detail {

namespace asio = boost::asio;
namespace beast = boost::beast;

std::chrono::milliseconds seconds(double s);
std::string lower(std::string s);

// Contexts whose pending handlers stop() can drop while their services stay alive for the I/O
// objects of connections the application still holds (a WsConnection kept past stop()).
struct IoContext : asio::io_context {
  using asio::io_context::io_context;
  void drop_handlers() { shutdown(); }
};
struct WorkerPool : asio::thread_pool {
  using asio::thread_pool::thread_pool;
  void drop_handlers() { shutdown(); }
};

struct Core {
  ServerConfig config;
  Router router;  // filled before start(), read-only afterwards
  // Owned here, not by the Server: sessions keep Core, so both outlive every session.
  std::unique_ptr<WorkerPool> pool;
  std::unique_ptr<IoContext> ioc;
  std::atomic<bool> dead{false};  // after stop(): nothing is posted any more
  std::atomic<bool> stopping{false};
  std::atomic<std::uint64_t> next_id{1};

  std::atomic<std::int64_t> http_connections{0}, ws_connections{0}, requests_total{0};
  std::atomic<std::int64_t> ws_sent{0}, ws_dropped{0}, ws_slow_closed{0}, ws_queue_peak{0};
  std::mutex status_mu;
  std::map<int, std::int64_t> by_status;

  Registry registry;

  void count_status(int status);

  // The one way net/ reports anything: through config.log, or to stderr without one. Called
  // from I/O threads and workers alike; a sink that throws loses the message, never a thread.
  void log(const std::string& level, const std::string& event, const std::string& message) const noexcept;
  // An I/O error. The ones a shutdown or a departing peer cause are expected and stay quiet.
  void fail(const beast::error_code& ec, const char* event, const char* level = "warning") const;
  // Runs a handler, mapping its exceptions to the product's error bodies; what is not a
  // reach::Error is a bug, logged, and answered without its details.
  Response guarded(const std::function<Response()>& handler) const;
};

}  // namespace reach::net::detail
