#pragma once
// One HTTP connection: reads a request's header, classifies it (Router), reads its body into
// memory or streams it into an upload file under the route's limit, hands it to the worker
// pool and writes the reply that comes back (a string, or a file streamed from disk), keeping
// the connection alive between requests. A WebSocket upgrade is checked (Origin, the route's
// on_upgrade on a worker) and the connection is handed over to a WsSession.
//
// Threads: all of it runs on the connection's strand except the handler and the static file
// lookup, which run on a worker and post their Reply back.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include "core.hpp"
#include "reach/net/server.hpp"
#include "router.hpp"

namespace reach::net::detail {

// What a worker hands back to the connection: a response, or a file to stream.
struct Reply {
  Response response;
  std::optional<beast::http::file_body::value_type> file;
  std::uint64_t file_size = 0;
};

class HttpSession : public std::enable_shared_from_this<HttpSession> {
public:
  HttpSession(asio::ip::tcp::socket&& socket, std::shared_ptr<Core> core);
  ~HttpSession();

  void start();     // registers the session and reads the first request
  void shutdown();  // stop(): closes the socket unless it became a WebSocket

private:
  void do_read();
  void on_header(beast::error_code ec, std::size_t);
  void read_body();
  void too_large();
  void remove_upload();
  void on_body(beast::error_code ec, std::size_t);
  void dispatch();
  template <class Body> void finish(beast::http::response<Body>& res, const Response& r);
  void send(Reply reply);
  template <class Res> void write(std::shared_ptr<Res> res);
  void drain();
  void drain_some();
  void close_now();
  void upgrade();
  void on_upgrade_decided(WsAccept acc);

  std::shared_ptr<Core> core_;  // first: destroyed last
  beast::tcp_stream stream_;
  beast::tcp_stream::executor_type ex_;  // the connection's strand (stream_ moves away on upgrade)
  beast::flat_buffer buffer_;
  std::uint64_t id_;
  std::string remote_;
  std::optional<beast::http::request_parser<beast::http::empty_body>> hp_;
  std::optional<beast::http::request_parser<beast::http::string_body>> sp_;
  std::optional<beast::http::request_parser<beast::http::file_body>> fp_;
  std::optional<beast::http::request<beast::http::empty_body>> upgrade_req_;
  Request req_;
  RouteMatch match_;  // of req_; its params already moved into req_
  std::filesystem::path upload_;  // the partial upload, removed unless handed to the handler
  unsigned version_ = 11;
  bool keep_alive_ = true, head_ = false, close_after_ = false, drain_after_ = false, upgraded_ = false;
  std::vector<char> drain_buf_;
  std::size_t drained_ = 0;
};

}  // namespace reach::net::detail
