#include "listener.hpp"

#include <boost/asio/post.hpp>
#include <boost/asio/strand.hpp>

#include "http_session.hpp"
#include "reach/core/errors.hpp"

namespace reach::net::detail {

using tcp = asio::ip::tcp;

Listener::Listener(std::shared_ptr<Core> core, const std::string& address, std::uint16_t port)
    : core_(std::move(core)), acceptor_(asio::make_strand(*core_->ioc)) {
  const std::string where = address + ":" + std::to_string(port);
  beast::error_code ec;
  auto addr = asio::ip::make_address(address, ec);
  if (ec) throw reach::Error("net.bind_failed", "cannot bind " + where + ": " + ec.message());
  tcp::endpoint ep{addr, port};
  auto check = [&] {
    if (ec) {
      beast::error_code ignored;
      acceptor_.close(ignored);
      throw reach::Error("net.bind_failed", "cannot bind " + where + ": " + ec.message());
    }
  };
  acceptor_.open(ep.protocol(), ec);
  check();
  acceptor_.set_option(asio::socket_base::reuse_address(true), ec);
  check();
  acceptor_.bind(ep, ec);
  check();
  acceptor_.listen(asio::socket_base::max_listen_connections, ec);
  check();
  port_ = acceptor_.local_endpoint().port();
}

void Listener::start() { do_accept(); }

void Listener::close() {
  asio::post(acceptor_.get_executor(), [this] {
    beast::error_code ec;
    acceptor_.close(ec);
  });
}

void Listener::do_accept() {
  acceptor_.async_accept(asio::make_strand(*core_->ioc), [this](beast::error_code ec, tcp::socket socket) {
    if (ec) {
      core_->fail(ec, "net.accept_failed", "error");
      if (ec == asio::error::operation_aborted || !acceptor_.is_open()) return;
    } else if (core_->stopping) {
      return;
    } else {
      auto open = core_->http_connections.load() + core_->ws_connections.load();
      if (open >= core_->config.limits.max_connections) {
        beast::error_code cec;
        socket.close(cec);  // over the limit: closed at once
      } else {
        ++core_->http_connections;
        std::make_shared<HttpSession>(std::move(socket), core_)->start();
      }
    }
    do_accept();
  });
}

}  // namespace reach::net::detail
