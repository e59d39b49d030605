#pragma once
// Accepts connections and starts an HttpSession for each, on a strand of its own. Past
// max_connections a connection is accepted and closed at once, so that the client learns it
// instead of waiting in the backlog.
#include <cstdint>
#include <memory>
#include <string>

#include <boost/asio/ip/tcp.hpp>

#include "core.hpp"

namespace reach::net::detail {

class Listener {
public:
  // Binds and listens on core's io_context; throws reach::Error("net.bind_failed") naming
  // address:port.
  Listener(std::shared_ptr<Core> core, const std::string& address, std::uint16_t port);

  std::uint16_t port() const { return port_; }
  void start();  // the accept loop; the Listener outlives it (stop() joins the I/O threads first)
  void close();  // thread-safe: the acceptor is closed on its strand

private:
  void do_accept();

  std::shared_ptr<Core> core_;
  asio::ip::tcp::acceptor acceptor_;
  std::uint16_t port_ = 0;
};

}  // namespace reach::net::detail
