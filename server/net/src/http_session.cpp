#include "http_session.hpp"

#include <algorithm>
#include <atomic>
#include <limits>

#include <unistd.h>

#include <boost/asio/dispatch.hpp>
#include <boost/asio/post.hpp>
#include <boost/beast/websocket/rfc6455.hpp>

#include "ws_session.hpp"

namespace reach::net::detail {
namespace {

namespace http = beast::http;
namespace websocket = beast::websocket;
namespace fs = std::filesystem;
using tcp = asio::ip::tcp;

// A handler's Response::body_file becomes the reply's file body.
void open_body_file(Reply& reply) {
  const fs::path path = *reply.response.body_file;
  http::file_body::value_type file;
  beast::error_code ec;
  file.open(path.c_str(), beast::file_mode::scan, ec);
  if (reply.response.remove_body_file) {
    std::error_code rec;
    fs::remove(path, rec);  // the open descriptor keeps the data until the write ends
  }
  if (ec) {
    reply.response = error_response(500, "server.internal", "cannot open the response body: " + ec.message());
    return;
  }
  reply.file_size = file.size();
  reply.file = std::move(file);
}

void serve_static(const StaticMount& m, const Request& req, Reply& reply) {
  auto hit = resolve_static(m, req.path);
  if (hit) {
    http::file_body::value_type file;
    beast::error_code ec;
    file.open(hit->file.c_str(), beast::file_mode::scan, ec);
    if (!ec) {
      reply.file_size = file.size();
      reply.file = std::move(file);
      reply.response.content_type = content_type_for(hit->file);
      if (hit->is_index) reply.response.headers.emplace_back("Cache-Control", "no-cache");
      return;
    }
  }
  reply.response = error_response(404, "http.not_found", "no file at " + req.path);
}

// On a worker: what the request gets, by what the router made of it.
void answer(const Core& core, Request& req, const RouteMatch& m, Reply& reply) {
  switch (m.kind) {
    case RouteKind::route:
      if (req.body_file) {
        std::error_code ec;
        req.body_bytes = static_cast<std::int64_t>(fs::file_size(*req.body_file, ec));
      }
      reply.response = core.guarded([&] { return m.route->handler(req); });
      if (reply.response.body_file) open_body_file(reply);
      break;
    case RouteKind::static_file:
      serve_static(*m.mount, req, reply);
      break;
    case RouteKind::not_allowed:
      reply.response = error_response(405, "http.method_not_allowed", req.method + " is not allowed on " + req.path);
      reply.response.headers.emplace_back("Allow", m.allow);
      break;
    case RouteKind::upgrade_required:
      reply.response = error_response(426, "http.upgrade_required", req.path + " is a WebSocket endpoint");
      reply.response.headers.emplace_back("Upgrade", "websocket");
      break;
    case RouteKind::bad:
      reply.response = error_response(400, "http.bad_request", "malformed request target");
      break;
    default:
      reply.response = error_response(404, "http.not_found", "no resource at " + req.path);
  }
}

// True when the client's Sec-WebSocket-Protocol list offers protocol.
bool offered(const std::string& list, const std::string& protocol) {
  bool found = false;
  std::size_t start = 0;
  while (start <= list.size()) {
    auto end = list.find(',', start);
    if (end == std::string::npos) end = list.size();
    std::string tok = list.substr(start, end - start);
    tok.erase(0, tok.find_first_not_of(" \t"));
    tok.erase(tok.find_last_not_of(" \t") + 1);
    if (tok == protocol) found = true;
    start = end + 1;
  }
  return found;
}

}  // namespace

HttpSession::HttpSession(tcp::socket&& socket, std::shared_ptr<Core> core)
    : core_(std::move(core)), stream_(std::move(socket)), ex_(stream_.get_executor()), id_(core_->next_id++) {
  beast::error_code ec;
  auto ep = stream_.socket().remote_endpoint(ec);
  if (!ec) remote_ = ep.address().to_string() + ":" + std::to_string(ep.port());
}

HttpSession::~HttpSession() {
  if (!upgraded_) --core_->http_connections;
  core_->registry.remove_http(id_);
}

void HttpSession::start() {
  core_->registry.add_http(id_, weak_from_this());
  asio::dispatch(ex_, beast::bind_front_handler(&HttpSession::do_read, shared_from_this()));
}

void HttpSession::shutdown() {
  asio::post(ex_, [self = shared_from_this()] {
    if (self->upgraded_) return;
    beast::error_code ec;
    self->stream_.socket().shutdown(tcp::socket::shutdown_both, ec);
    self->stream_.close();
  });
}

void HttpSession::do_read() {
  if (core_->stopping) return close_now();
  hp_.emplace();
  hp_->header_limit(static_cast<std::uint32_t>(core_->config.limits.max_header_bytes));
  // The route's limit is applied once the header is known. (Not boost::none: Beast 1.74
  // compares Content-Length against the optional and an empty one always "exceeds".)
  hp_->body_limit(std::numeric_limits<std::uint64_t>::max());
  stream_.expires_after(seconds(core_->config.limits.http_idle_timeout_s));
  http::async_read_header(stream_, buffer_, *hp_, beast::bind_front_handler(&HttpSession::on_header, shared_from_this()));
}

void HttpSession::on_header(beast::error_code ec, std::size_t) {
  if (ec == http::error::end_of_stream) return close_now();
  if (ec) {
    if (ec.category() == http::make_error_code(http::error::bad_target).category()) {
      close_after_ = true;
      Response r = ec == http::error::header_limit
                       ? error_response(431, "http.header_too_large", "request header too large")
                       : error_response(400, "http.bad_request", "malformed request: " + ec.message());
      return send(Reply{std::move(r), std::nullopt, 0});
    }
    core_->fail(ec, "net.http_read_header_failed");
    return close_now();
  }
  ++core_->requests_total;
  stream_.expires_after(seconds(core_->config.limits.http_read_timeout_s));
  auto& h = hp_->get();
  version_ = h.version();
  keep_alive_ = h.keep_alive();
  head_ = h.method() == http::verb::head;
  close_after_ = false;
  drain_after_ = false;
  req_ = Request{};
  req_.method = std::string(h.method_string());
  req_.target = std::string(h.target());
  req_.remote = remote_;
  for (const auto& f : h) req_.headers.emplace_back(lower(std::string(f.name_string())), std::string(f.value()));

  auto target = parse_target(req_.target);
  match_ = RouteMatch{};
  if (!target) {
    match_.kind = RouteKind::bad;
  } else {
    req_.path = target->path;
    req_.query = std::move(target->query);
    match_ = core_->router.match(req_.method, *target, websocket::is_upgrade(h));
    req_.params = std::move(match_.params);
  }
  if (match_.kind == RouteKind::ws) return upgrade();

  std::int64_t limit = match_.route ? match_.route->options.max_body_bytes : 64 * 1024;
  auto cl = hp_->content_length();
  if (cl && *cl > static_cast<std::uint64_t>(limit)) return too_large();

  if (match_.route && match_.route->options.stream_body_to) {
    fp_.emplace(std::move(*hp_));
    hp_.reset();
    fp_->body_limit(static_cast<std::uint64_t>(limit));
    static std::atomic<std::uint64_t> n_uploads{0};
    upload_ = *match_.route->options.stream_body_to /
              ("upload-" + std::to_string(::getpid()) + "-" + std::to_string(id_) + "-" +
               std::to_string(n_uploads++) + ".part");
    beast::error_code fec;
    fp_->get().body().open(upload_.c_str(), beast::file_mode::write_new, fec);
    if (fec) {
      core_->log("error", "net.upload_create_failed", "cannot create " + upload_.string() + ": " + fec.message());
      upload_.clear();
      close_after_ = true;
      return send(Reply{error_response(500, "server.internal", "cannot store the upload"), std::nullopt, 0});
    }
  } else {
    sp_.emplace(std::move(*hp_));
    hp_.reset();
    sp_->body_limit(static_cast<std::uint64_t>(limit));
  }
  bool done = fp_ ? fp_->is_done() : sp_->is_done();
  if (done) return on_body({}, 0);
  // curl and other clients wait for "100 Continue" before sending a large body.
  if (lower(req_.header("expect").value_or("")) == "100-continue") {
    auto res = std::make_shared<http::response<http::empty_body>>(http::status::continue_, version_);
    http::async_write(stream_, *res, [self = shared_from_this(), res](beast::error_code ec, std::size_t) {
      if (ec) {
        self->core_->fail(ec, "net.http_write_continue_failed");
        return self->close_now();
      }
      self->read_body();
    });
    return;
  }
  read_body();
}

void HttpSession::read_body() {
  if (fp_) http::async_read(stream_, buffer_, *fp_, beast::bind_front_handler(&HttpSession::on_body, shared_from_this()));
  else http::async_read(stream_, buffer_, *sp_, beast::bind_front_handler(&HttpSession::on_body, shared_from_this()));
}

void HttpSession::too_large() {
  close_after_ = true;
  drain_after_ = true;  // the client may still be sending: read and discard before closing
  send(Reply{error_response(413, "http.body_too_large", "request body too large"), std::nullopt, 0});
}

void HttpSession::remove_upload() {
  if (upload_.empty()) return;
  if (fp_) {
    beast::error_code ec;
    fp_->get().body().file().close(ec);
  }
  std::error_code ec;
  fs::remove(upload_, ec);
  upload_.clear();
}

void HttpSession::on_body(beast::error_code ec, std::size_t) {
  if (ec == http::error::body_limit) {
    remove_upload();
    return too_large();
  }
  if (ec) {
    remove_upload();
    if (ec.category() == http::make_error_code(http::error::bad_target).category() &&
        ec != http::error::partial_message) {
      close_after_ = true;
      return send(Reply{error_response(400, "http.bad_request", "malformed request: " + ec.message()), std::nullopt, 0});
    }
    core_->fail(ec, "net.http_read_body_failed");
    return close_now();
  }
  if (sp_) {
    keep_alive_ = sp_->get().keep_alive();
    req_.body = std::move(sp_->get().body());
    req_.body_bytes = static_cast<std::int64_t>(req_.body.size());
    sp_.reset();
  } else if (fp_) {
    keep_alive_ = fp_->get().keep_alive();
    beast::error_code cec;
    fp_->get().body().file().close(cec);
    fp_.reset();
    req_.body_file = upload_;
    upload_.clear();  // the handler owns the file now
  }
  dispatch();
}

// Hands the request to the worker pool; the reply comes back on this connection's strand.
void HttpSession::dispatch() {
  auto self = shared_from_this();
  asio::post(*core_->pool, [self, req = std::move(req_), match = match_]() mutable {
    auto reply = std::make_shared<Reply>();
    answer(*self->core_, req, match, *reply);
    asio::post(self->ex_, [self, reply] { self->send(std::move(*reply)); });
  });
  if (match_.kind == RouteKind::bad) close_after_ = true;
}

template <class Body> void HttpSession::finish(http::response<Body>& res, const Response& r) {
  res.result(static_cast<unsigned>(r.status));
  res.version(version_);
  res.set(http::field::server, "reach");
  res.set(http::field::content_type, r.content_type);
  for (const auto& [k, v] : r.headers) res.set(k, v);
  res.keep_alive(keep_alive_ && !close_after_ && !core_->stopping);
}

void HttpSession::send(Reply reply) {
  core_->count_status(reply.response.status);
  stream_.expires_after(seconds(core_->config.limits.http_read_timeout_s));
  if (reply.file && !head_) {
    auto res = std::make_shared<http::response<http::file_body>>();
    finish(*res, reply.response);
    res->body() = std::move(*reply.file);
    res->prepare_payload();
    write(res);
  } else if (head_) {
    auto res = std::make_shared<http::response<http::empty_body>>();
    finish(*res, reply.response);
    res->content_length(reply.file ? reply.file_size : reply.response.body.size());
    write(res);
  } else {
    auto res = std::make_shared<http::response<http::string_body>>();
    finish(*res, reply.response);
    res->body() = std::move(reply.response.body);
    res->prepare_payload();
    write(res);
  }
}

template <class Res> void HttpSession::write(std::shared_ptr<Res> res) {
  bool close = !res->keep_alive();
  http::async_write(stream_, *res, [self = shared_from_this(), res, close](beast::error_code ec, std::size_t) {
    if (ec) {
      self->core_->fail(ec, "net.http_write_failed");
      return self->close_now();
    }
    if (self->drain_after_) return self->drain();
    if (close) return self->close_now();
    self->do_read();
  });
}

// After a refused body: stop sending, read and discard what the client still sends (up to
// 5 s and 256 MB) so that it sees the response instead of a reset.
void HttpSession::drain() {
  beast::error_code ec;
  stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
  stream_.expires_after(std::chrono::seconds(5));
  drain_buf_.resize(64 * 1024);
  drain_some();
}

void HttpSession::drain_some() {
  stream_.async_read_some(asio::buffer(drain_buf_), [self = shared_from_this()](beast::error_code ec, std::size_t n) {
    self->drained_ += n;
    if (ec || self->drained_ > (256u << 20)) return self->close_now();
    self->drain_some();
  });
}

void HttpSession::close_now() {
  remove_upload();
  beast::error_code ec;
  stream_.socket().shutdown(tcp::socket::shutdown_both, ec);
  stream_.close();
}

void HttpSession::upgrade() {
  // Origin check: the server's own origin, the allowed ones, or none (not a browser).
  if (auto origin = req_.header("origin")) {
    auto host = req_.header("host").value_or("");
    const auto& allowed = core_->config.limits.allowed_origins;
    bool ok = *origin == "http://" + host || *origin == "https://" + host ||
              std::find(allowed.begin(), allowed.end(), *origin) != allowed.end();
    if (!ok) {
      close_after_ = true;
      return send(Reply{error_response(403, "http.origin_not_allowed", "origin " + *origin + " is not allowed"),
                        std::nullopt, 0});
    }
  }
  upgrade_req_ = hp_->release();
  hp_.reset();
  auto self = shared_from_this();
  asio::post(*core_->pool, [self, req = req_, entry = match_.ws]() mutable {
    auto acc = std::make_shared<WsAccept>();
    try {
      *acc = entry->route.on_upgrade ? entry->route.on_upgrade(req) : WsAccept{true, {}, "", "", "", {}};
    } catch (...) {
      acc->accept = false;
      acc->refusal = self->core_->guarded([]() -> Response { throw; });
    }
    asio::post(self->ex_, [self, acc] { self->on_upgrade_decided(std::move(*acc)); });
  });
}

void HttpSession::on_upgrade_decided(WsAccept acc) {
  if (core_->stopping) return close_now();
  if (!acc.accept) {
    if (acc.refusal.status < 400)  // a refusal must read as one
      acc.refusal = error_response(403, "http.upgrade_refused", "the upgrade was refused");
    close_after_ = true;
    return send(Reply{std::move(acc.refusal), std::nullopt, 0});
  }
  // Echo the subprotocol only when the client offered it.
  if (!acc.subprotocol.empty() && !offered(req_.header("sec-websocket-protocol").value_or(""), acc.subprotocol))
    acc.subprotocol.clear();
  upgraded_ = true;
  --core_->http_connections;
  ++core_->ws_connections;
  core_->count_status(101);
  core_->registry.remove_http(id_);
  auto ws = std::make_shared<WsSession>(std::move(stream_), core_, match_.ws, std::move(req_), std::move(acc),
                                        std::move(buffer_));
  ws->run(std::move(*upgrade_req_));
}

}  // namespace reach::net::detail
