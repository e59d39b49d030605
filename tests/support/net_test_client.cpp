#include "net_test_client.hpp"

#include <chrono>
#include <limits>
#include <stdexcept>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

namespace reach::net::test {
namespace {
namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using clock = std::chrono::steady_clock;

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::chrono::milliseconds ms(double s) { return std::chrono::milliseconds(static_cast<std::int64_t>(s * 1000)); }

// Runs ioc until done is set or the deadline passes; false on timeout.
bool drive(asio::io_context& ioc, const bool& done, clock::time_point deadline) {
  while (!done) {
    if (ioc.stopped()) ioc.restart();
    if (ioc.run_one_until(deadline) == 0) {
      if (done) break;
      if (clock::now() >= deadline || ioc.stopped()) return done;
    }
  }
  return true;
}

tcp::endpoint local(std::uint16_t port) { return {asio::ip::make_address("127.0.0.1"), port}; }

template <class Fields> std::map<std::string, std::string> header_map(const Fields& f) {
  std::map<std::string, std::string> out;
  for (const auto& h : f) out[lower(std::string(h.name_string()))] = std::string(h.value());
  return out;
}
}  // namespace

std::string HttpResult::header(const std::string& name) const {
  auto it = headers.find(name);
  return it == headers.end() ? "" : it->second;
}

struct HttpClient::Impl {
  asio::io_context ioc;
  beast::tcp_stream stream{ioc};
  beast::flat_buffer buffer;
  std::uint16_t port;
  double timeout_s;
  bool open = false;
  int connects = 0;

  beast::error_code connect() {
    beast::error_code ec;
    bool done = false;
    stream.expires_after(ms(timeout_s));
    stream.async_connect(local(port), [&](beast::error_code e) { ec = e; done = true; });
    if (!drive(ioc, done, clock::now() + ms(timeout_s + 1))) return asio::error::timed_out;
    if (!ec) {
      open = true;
      ++connects;
      buffer.clear();
    }
    return ec;
  }

  void close() {
    beast::error_code ec;
    stream.socket().shutdown(tcp::socket::shutdown_both, ec);
    stream.close();
    open = false;
  }
};

HttpClient::HttpClient(std::uint16_t port, double timeout_s) : impl_(std::make_unique<Impl>()) {
  impl_->port = port;
  impl_->timeout_s = timeout_s;
}
HttpClient::~HttpClient() = default;
int HttpClient::connects() const { return impl_->connects; }

HttpResult HttpClient::request(const std::string& method, const std::string& target, const std::string& body,
                               const Headers& headers) {
  auto& im = *impl_;
  HttpResult out;
  if (!im.open) {
    if (auto ec = im.connect()) {
      out.error = "connect: " + ec.message();
      return out;
    }
  }
  http::request<http::string_body> req;
  req.method_string(method);
  req.target(target);
  req.version(11);
  req.set(http::field::host, "127.0.0.1:" + std::to_string(im.port));
  bool chunked = false;
  for (const auto& [k, v] : headers) {
    if (lower(k) == "transfer-encoding" && lower(v) == "chunked") chunked = true;
    else req.set(k, v);
  }
  req.body() = body;
  if (chunked) req.chunked(true);
  else if (!body.empty() || method == "POST" || method == "PUT" || method == "PATCH") req.prepare_payload();

  auto deadline = clock::now() + ms(im.timeout_s + 1);
  bool done = false;
  beast::error_code wec, rec;
  im.stream.expires_after(ms(im.timeout_s));
  http::async_write(im.stream, req, [&](beast::error_code e, std::size_t) { wec = e; done = true; });
  if (!drive(im.ioc, done, deadline)) wec = asio::error::timed_out;
  // Even when the write failed the server may have answered (e.g. 413 before the whole body).
  http::response_parser<http::string_body> parser;
  parser.body_limit(std::numeric_limits<std::uint64_t>::max());  // not none: see server.cpp
  if (method == "HEAD") parser.skip(true);
  done = false;
  im.stream.expires_after(ms(im.timeout_s));
  http::async_read(im.stream, im.buffer, parser, [&](beast::error_code e, std::size_t) { rec = e; done = true; });
  if (!drive(im.ioc, done, deadline)) rec = asio::error::timed_out;
  if (rec) {
    out.error = (wec ? "write: " + wec.message() + "; " : std::string()) + "read: " + rec.message();
    im.close();
    return out;
  }
  auto& res = parser.get();
  out.status = static_cast<int>(res.result_int());
  out.headers = header_map(res);
  out.body = std::move(res.body());
  if (!res.keep_alive() || wec) im.close();
  return out;
}

HttpResult http(std::uint16_t port, const std::string& method, const std::string& target, const std::string& body,
                const Headers& headers) {
  HttpClient c(port);
  return c.request(method, target, body, headers);
}

std::string raw_exchange(std::uint16_t port, const std::string& bytes, double timeout_s) {
  asio::io_context ioc;
  beast::tcp_stream stream(ioc);
  auto deadline = clock::now() + ms(timeout_s);
  bool done = false;
  beast::error_code ec;
  stream.async_connect(local(port), [&](beast::error_code e) { ec = e; done = true; });
  if (!drive(ioc, done, deadline) || ec) return {};
  done = false;
  asio::async_write(stream, asio::buffer(bytes), [&](beast::error_code e, std::size_t) { ec = e; done = true; });
  if (!drive(ioc, done, deadline)) return {};
  std::string out;
  char buf[4096];
  for (;;) {
    done = false;
    std::size_t n = 0;
    stream.async_read_some(asio::buffer(buf), [&](beast::error_code e, std::size_t k) { ec = e; n = k; done = true; });
    if (!drive(ioc, done, deadline)) break;
    out.append(buf, n);
    if (ec) break;
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
struct WsClient::Impl {
  asio::io_context ioc;
  websocket::stream<beast::tcp_stream> ws{ioc};
  beast::flat_buffer buffer;
  HttpResult response;
  bool accepted = false;
  bool read_pending = false, read_done = false, closed = false;
  beast::error_code read_ec;
  int close_code = 0;

  void start_read() {
    read_pending = true;
    read_done = false;
    ws.async_read(buffer, [this](beast::error_code e, std::size_t) {
      read_ec = e;
      read_done = true;
      read_pending = false;
    });
  }
  void mark_closed() {
    closed = true;
    close_code = ws.reason().code;
  }
};

WsClient::WsClient() : impl_(std::make_unique<Impl>()) {}
WsClient::WsClient(WsClient&&) noexcept = default;
WsClient& WsClient::operator=(WsClient&&) noexcept = default;
WsClient::~WsClient() {
  if (impl_ && impl_->accepted && !impl_->closed) {
    beast::error_code ec;
    beast::get_lowest_layer(impl_->ws).socket().close(ec);
  }
}

WsClient WsClient::connect(std::uint16_t port, const std::string& target, const WsOptions& options) {
  WsClient c;
  auto& im = *c.impl_;
  auto deadline = clock::now() + ms(options.timeout_s);
  auto& sock = beast::get_lowest_layer(im.ws).socket();
  sock.open(tcp::v4());
  if (options.receive_buffer_bytes > 0) sock.set_option(asio::socket_base::receive_buffer_size(options.receive_buffer_bytes));
  bool done = false;
  beast::error_code ec;
  beast::get_lowest_layer(im.ws).expires_after(ms(options.timeout_s));
  sock.async_connect(local(port), [&](beast::error_code e) { ec = e; done = true; });
  if (!drive(im.ioc, done, deadline) || ec) {
    im.response.error = "connect: " + (ec ? ec.message() : std::string("timeout"));
    return c;
  }
  auto headers = options.headers;
  auto sub = options.subprotocol;
  im.ws.set_option(websocket::stream_base::decorator([headers, sub](websocket::request_type& req) {
    for (const auto& [k, v] : headers) req.set(k, v);
    if (!sub.empty()) req.set(http::field::sec_websocket_protocol, sub);
  }));
  websocket::response_type res;
  done = false;
  im.ws.async_handshake(res, "127.0.0.1:" + std::to_string(port), target, [&](beast::error_code e) {
    ec = e;
    done = true;
  });
  if (!drive(im.ioc, done, deadline)) ec = asio::error::timed_out;
  im.response.status = static_cast<int>(res.result_int());
  im.response.headers = header_map(res);
  im.response.body = res.body();
  if (ec) {
    im.response.error = "handshake: " + ec.message();
    return c;
  }
  beast::get_lowest_layer(im.ws).expires_never();
  im.accepted = true;
  return c;
}

bool WsClient::accepted() const { return impl_->accepted; }
const HttpResult& WsClient::response() const { return impl_->response; }
bool WsClient::closed() const { return impl_->closed; }
int WsClient::close_code() const { return impl_->close_code; }


void WsClient::send(const std::string& text) {
  auto& im = *impl_;
  if (!im.accepted || im.closed) throw std::runtime_error("WsClient::send on a closed connection");
  im.ws.text(true);
  bool done = false;
  beast::error_code ec;
  im.ws.async_write(asio::buffer(text), [&](beast::error_code e, std::size_t) { ec = e; done = true; });
  if (!drive(im.ioc, done, clock::now() + std::chrono::seconds(10)) || ec)
    throw std::runtime_error("WsClient::send failed: " + ec.message());
}

void WsClient::send_binary(const std::string& data) {
  auto& im = *impl_;
  if (!im.accepted || im.closed) throw std::runtime_error("WsClient::send_binary on a closed connection");
  im.ws.binary(true);
  bool done = false;
  beast::error_code ec;
  im.ws.async_write(asio::buffer(data), [&](beast::error_code e, std::size_t) { ec = e; done = true; });
  if (!drive(im.ioc, done, clock::now() + std::chrono::seconds(10)) || ec)
    throw std::runtime_error("WsClient::send_binary failed: " + ec.message());
}

std::optional<std::string> WsClient::receive(double timeout_s) {
  auto& im = *impl_;
  if (!im.accepted || im.closed) return std::nullopt;
  if (!im.read_pending && !im.read_done) im.start_read();
  if (!drive(im.ioc, im.read_done, clock::now() + ms(timeout_s))) return std::nullopt;
  im.read_done = false;
  if (im.read_ec) {
    im.mark_closed();
    return std::nullopt;
  }
  std::string text = beast::buffers_to_string(im.buffer.data());
  im.buffer.consume(im.buffer.size());
  return text;
}

void WsClient::close(std::uint16_t code) {
  auto& im = *impl_;
  if (!im.accepted || im.closed) return;
  bool done = false;
  beast::error_code ec;
  im.ws.async_close(websocket::close_reason(code), [&](beast::error_code e) { ec = e; done = true; });
  drive(im.ioc, done, clock::now() + std::chrono::seconds(3));
  im.closed = true;
}

}  // namespace reach::net::test
