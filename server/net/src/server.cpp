// The Server facade: registration before start(), the threads, the orderly stop, publish()
// and the counters. The work itself is done by the Listener, the sessions and the Registry.
//
// Threads: n_io_threads run the io_context (every connection on its own strand); handlers run
// on a thread_pool and post their results back to the connection's strand.
#include <chrono>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include <boost/asio/executor_work_guard.hpp>

#include "core.hpp"
#include "http_session.hpp"
#include "listener.hpp"
#include "reach/core/errors.hpp"
#include "reach/net/server.hpp"
#include "ws_session.hpp"

namespace reach::net {

using detail::asio::io_context;

struct Server::Impl {
  std::shared_ptr<detail::Core> core = std::make_shared<detail::Core>();
  std::unique_ptr<detail::Listener> listener;
  std::optional<detail::asio::executor_work_guard<io_context::executor_type>> work;
  std::vector<std::thread> io_threads;
  std::uint16_t port = 0;  // kept past stop(), when the listener is gone
  bool started = false, stopped = false;
  std::mutex stop_mu;

  void require_not_started() const {
    if (started) throw reach::Error("net.already_started", "routes are registered before start()");
  }
};

Server::Server(ServerConfig config) : impl_(std::make_unique<Impl>()) {
  require_positive("n_io_threads", config.n_io_threads);
  require_positive("n_worker_threads", config.n_worker_threads);
  impl_->core->config = std::move(config);
}

Server::~Server() { stop(); }

void Server::route(const std::string& method, const std::string& pattern, Handler handler, RouteOptions options) {
  impl_->require_not_started();
  impl_->core->router.add_route(method, pattern, std::move(handler), std::move(options));
}

void Server::websocket(const std::string& pattern, WsRoute route) {
  impl_->require_not_started();
  impl_->core->router.add_websocket(pattern, std::move(route));
}

void Server::static_files(const std::string& prefix, const std::filesystem::path& root, const std::string& fallback,
                          const std::vector<std::string>& exclude) {
  impl_->require_not_started();
  impl_->core->router.add_static(prefix, root, fallback, exclude);
}

void Server::start() {
  auto& im = *impl_;
  if (im.started) throw reach::Error("net.already_started", "the server was already started");
  const auto& cfg = im.core->config;
  auto& ioc = im.core->ioc;
  ioc = std::make_unique<detail::IoContext>(cfg.n_io_threads);
  im.listener = std::make_unique<detail::Listener>(im.core, cfg.bind_address, cfg.port);
  im.port = im.listener->port();
  im.core->pool = std::make_unique<detail::WorkerPool>(static_cast<std::size_t>(cfg.n_worker_threads));
  im.work.emplace(ioc->get_executor());
  im.started = true;
  im.listener->start();
  for (int i = 0; i < cfg.n_io_threads; ++i) im.io_threads.emplace_back([c = ioc.get()] { c->run(); });
}

void Server::stop() {
  auto& im = *impl_;
  std::lock_guard lk(im.stop_mu);
  if (!im.started || im.stopped) return;
  im.stopped = true;
  auto& core = *im.core;
  core.stopping = true;
  im.listener->close();
  {
    auto live = core.registry.live();
    for (auto& s : live.http) s->shutdown();
    for (auto& s : live.ws) s->shutdown();
  }
  // Give the close handshakes up to 1.5 s, then stop the io_context regardless.
  core.registry.wait_empty(std::chrono::milliseconds(1500));
  im.work.reset();
  core.ioc->stop();
  for (auto& t : im.io_threads) t.join();
  im.io_threads.clear();
  core.pool->join();  // running handlers finish; their replies go nowhere
  core.dead = true;
  im.listener.reset();
  // Abandoned handlers (and the sessions only they hold) are destroyed now; the contexts
  // themselves live on in Core until the last session the application holds is gone.
  core.ioc->drop_handlers();
  core.pool->drop_handlers();
}

std::uint16_t Server::port() const { return impl_->port; }

int Server::publish(const std::string& channel, const std::string& text, Priority priority) {
  return impl_->core->registry.publish(channel, text, priority);
}

int Server::channel_size(const std::string& channel) const { return impl_->core->registry.channel_size(channel); }

ServerStats Server::stats() const {
  auto& core = *impl_->core;
  ServerStats s;
  s.http_connections = core.http_connections;
  s.ws_connections = core.ws_connections;
  s.requests_total = core.requests_total;
  {
    std::lock_guard lk(core.status_mu);
    s.responses_by_status = core.by_status;
  }
  s.ws_messages_sent = core.ws_sent;
  s.ws_messages_dropped = core.ws_dropped;
  s.ws_slow_closed = core.ws_slow_closed;
  s.ws_queue_peak = core.ws_queue_peak;
  return s;
}

}  // namespace reach::net
