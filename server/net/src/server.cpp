// The Beast side of reach::net: listener, HTTP sessions, WebSocket sessions, the broadcaster.
// Threads: n_io_threads run the io_context (every connection on its own strand); handlers run
// on a thread_pool and post their results back to the connection's strand.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <limits>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <iostream>
#include <mutex>
#include <thread>

#include <unistd.h>

#include <boost/asio/bind_executor.hpp>
#include <boost/asio/dispatch.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/asio/thread_pool.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include "reach/core/errors.hpp"
#include "reach/net/server.hpp"
#include "util.hpp"

namespace reach::net {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
namespace fs = std::filesystem;

// Expected codes on shutdown or a peer going away stay quiet; anything else goes to stderr.
void fail(const beast::error_code& ec, const char* what) {
  if (!ec) return;
  if (ec == asio::error::operation_aborted || ec == websocket::error::closed ||
      ec == http::error::end_of_stream || ec == asio::error::eof || ec == beast::error::timeout ||
      ec == asio::error::connection_reset || ec == asio::error::broken_pipe ||
      ec == asio::error::not_connected || ec == asio::error::bad_descriptor)
    return;
  std::cerr << "reach.net: " << what << ": " << ec.message() << "\n";
}

std::chrono::milliseconds seconds(double s) {
  return std::chrono::milliseconds(static_cast<std::int64_t>(s * 1000.0));
}

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

struct RouteEntry {
  std::string method;
  std::vector<std::string> pattern;
  Handler handler;
  RouteOptions options;
};
struct WsEntry {
  std::vector<std::string> pattern;
  WsRoute route;
};

class WsSession;
class HttpSession;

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

// State shared by the server and its sessions; sessions keep it alive while they exist.
struct Core {
  ServerConfig config;
  std::vector<RouteEntry> routes;
  std::vector<WsEntry> ws_routes;
  std::vector<detail::StaticMount> mounts;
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

  mutable std::mutex reg_mu;
  std::map<std::uint64_t, std::weak_ptr<HttpSession>> http_sessions;
  std::map<std::uint64_t, std::weak_ptr<WsSession>> ws_sessions;
  std::map<std::string, std::map<std::uint64_t, std::weak_ptr<WsSession>>> channels;
  std::condition_variable reg_cv;  // signalled when a session leaves (stop() waits on it)

  void count_status(int status) {
    std::lock_guard lk(status_mu);
    ++by_status[status];
  }
};

// Runs a handler, mapping exceptions to the product's error bodies.
template <class F> Response guarded(F&& f) {
  try {
    return f();
  } catch (const reach::InvalidArgument& e) {
    return error_response(400, e.code(), e.what(), e.param());
  } catch (const reach::Error& e) {
    return error_response(500, e.code(), e.what());
  } catch (const std::exception& e) {
    std::cerr << "reach.net: handler failed: " << e.what() << "\n";
    return error_response(500, "server.internal", "internal error");
  } catch (...) {
    std::cerr << "reach.net: handler failed with a non-standard exception\n";
    return error_response(500, "server.internal", "internal error");
  }
}

// ---------------------------------------------------------------------------------------------
class WsSession : public WsConnection, public std::enable_shared_from_this<WsSession> {
public:
  WsSession(beast::tcp_stream&& stream, std::shared_ptr<Core> core, const WsEntry* entry,
            Request req, WsAccept accept, beast::flat_buffer&& leftover)
      : core_(std::move(core)),
        ws_(std::move(stream)),
        buffer_(std::move(leftover)),
        entry_(entry),
        req_(std::move(req)),
        accept_(std::move(accept)),
        id_(core_->next_id++),
        ex_(ws_.get_executor()),
        work_(asio::make_strand(*core_->pool)),
        close_timer_(ex_) {}

  ~WsSession() override {
    std::lock_guard lk(core_->reg_mu);
    core_->ws_sessions.erase(id_);
    auto it = core_->channels.find(accept_.channel);
    if (it != core_->channels.end()) {
      it->second.erase(id_);
      if (it->second.empty()) core_->channels.erase(it);
    }
    core_->reg_cv.notify_all();
  }

  std::uint64_t id() const override { return id_; }
  const std::string& channel() const override { return accept_.channel; }
  const std::string& role() const override { return accept_.role; }
  const Request& upgrade_request() const override { return req_; }
  std::uint64_t dropped() const override { return dropped_.load(); }
  void send(std::string text, Priority priority) override { enqueue(std::move(text), priority); }
  void close(std::uint16_t code, const std::string& reason) override {
    if (core_->dead) return;
    asio::post(ex_, [self = shared_from_this(), code, reason] { self->do_close(code, reason); });
  }

  // Queues text; false when the connection is closing or was closed for falling behind.
  bool enqueue(std::string text, Priority priority) {
    if (closing_.load() || core_->dead) return false;
    bool kick = false, slow = false;
    {
      std::lock_guard lk(q_mu_);
      auto limit = static_cast<std::size_t>(std::max(1, core_->config.limits.ws_send_queue));
      if (queue_.size() >= limit) {
        auto it = std::find_if(queue_.begin(), queue_.end(),
                               [](const Msg& m) { return m.priority == Priority::droppable; });
        if (it != queue_.end()) {
          queue_.erase(it);
          ++dropped_;
          ++core_->ws_dropped;
        } else if (priority == Priority::droppable) {
          // Nothing older to supersede: the new droppable frame is the one that goes.
          ++dropped_;
          ++core_->ws_dropped;
          return false;
        } else {
          slow = true;
        }
      }
      if (!slow) {
        queue_.push_back(Msg{std::move(text), priority});
        auto n = static_cast<std::int64_t>(queue_.size());
        auto peak = core_->ws_queue_peak.load();
        while (n > peak && !core_->ws_queue_peak.compare_exchange_weak(peak, n)) {}
        if (!writing_ && open_) kick = writing_ = true;
      }
    }
    if (slow) {
      if (!closing_.exchange(true)) {
        ++core_->ws_slow_closed;
        asio::post(ex_, [self = shared_from_this()] { self->start_close(1008, "slow consumer"); });
      }
      return false;
    }
    if (kick) asio::post(ex_, [self = shared_from_this()] { self->write_next(); });
    return true;
  }

  void run(http::request<http::empty_body> upgrade) {
    auto t = websocket::stream_base::timeout::suggested(beast::role_type::server);
    t.handshake_timeout = std::chrono::seconds(5);
    // Beast pings after one idle interval and closes after a second one.
    t.idle_timeout = seconds(core_->config.limits.ws_idle_timeout_s / 2.0);
    t.keep_alive_pings = true;
    beast::get_lowest_layer(ws_).expires_never();
    ws_.set_option(t);
    ws_.read_message_max(static_cast<std::uint64_t>(core_->config.limits.ws_max_message_bytes));
    std::string sub = accept_.subprotocol;
    ws_.set_option(websocket::stream_base::decorator([sub](websocket::response_type& res) {
      res.set(http::field::server, "reach");
      if (!sub.empty()) res.set(http::field::sec_websocket_protocol, sub);
    }));
    upgrade_ = std::move(upgrade);
    ws_.async_accept(upgrade_, beast::bind_front_handler(&WsSession::on_accept, shared_from_this()));
  }

  // stop(): a close frame 1001.
  void shutdown() { close(websocket::close_code::going_away, "server stopping"); }

private:
  struct Msg {
    std::string text;
    Priority priority;
  };

  void on_accept(beast::error_code ec) {
    if (ec) {
      fail(ec, "ws accept");
      --core_->ws_connections;
      ended_ = true;
      return;
    }
    {
      std::lock_guard lk(q_mu_);
      open_ = true;
    }
    // The greeting goes out before anything published on the channel (hello comes first).
    for (auto& g : accept_.greeting) send(std::move(g), Priority::reliable);
    accept_.greeting.clear();
    {
      std::lock_guard lk(core_->reg_mu);
      core_->ws_sessions[id_] = weak_from_this();
      core_->channels[accept_.channel][id_] = weak_from_this();
    }
    // A close asked for during the handshake (stop(), close()) happens now.
    if (core_->stopping && !pending_close_)
      pending_close_ = std::make_pair(std::uint16_t(websocket::close_code::going_away), std::string("server stopping"));
    if (pending_close_) {
      auto [code, reason] = *pending_close_;
      pending_close_.reset();
      start_close(code, reason);
    }
    {
      std::lock_guard lk(q_mu_);
      if (!queue_.empty() && !writing_ && !closing_) {
        writing_ = true;
        asio::post(ex_, [self = shared_from_this()] { self->write_next(); });
      }
    }
    if (entry_->route.on_open)
      asio::post(work_, [self = shared_from_this()] {
        try {
          self->entry_->route.on_open(self);
        } catch (const std::exception& e) {
          std::cerr << "reach.net: on_open failed: " << e.what() << "\n";
        }
      });
    do_read();
  }

  void do_read() {
    ws_.async_read(buffer_, beast::bind_front_handler(&WsSession::on_read, shared_from_this()));
  }

  void on_read(beast::error_code ec, std::size_t) {
    if (ec) {
      fail(ec, "ws read");
      end();
      return;
    }
    const bool binary = !ws_.got_text();
    if (binary && !entry_->route.on_binary) {
      buffer_.consume(buffer_.size());
      start_close(websocket::close_code::unknown_data, "text frames only");
      return;
    }
    std::string text = beast::buffers_to_string(buffer_.data());
    buffer_.consume(buffer_.size());
    if ((binary || entry_->route.on_message) && !closing_) {
      ++inflight_;
      asio::post(work_, [self = shared_from_this(), text = std::move(text), binary] {
        try {
          if (binary) self->entry_->route.on_binary(self, text);
          else self->entry_->route.on_message(self, text);
        } catch (const std::exception& e) {
          std::cerr << "reach.net: on_message failed: " << e.what() << "\n";
        }
        asio::post(self->ex_, [self] { self->message_done(); });
      });
    }
    // Backpressure: a client outrunning its handlers is not read until they catch up.
    if (inflight_ >= kMaxInflight) {
      read_paused_ = true;
      return;
    }
    do_read();
  }

  void message_done() {  // on the strand
    --inflight_;
    if (read_paused_ && inflight_ <= kMaxInflight / 2 && !ended_) {
      read_paused_ = false;
      do_read();
    }
  }

  void write_next() {  // on the strand, writing_ is true
    if (ended_ || closing_) {
      writing_done();
      return;
    }
    {
      std::lock_guard lk(q_mu_);
      if (queue_.empty()) {
        writing_ = false;
        return;
      }
      current_ = std::move(queue_.front().text);
      queue_.pop_front();
    }
    ws_.text(true);
    ws_.async_write(asio::buffer(current_), beast::bind_front_handler(&WsSession::on_write, shared_from_this()));
  }

  void on_write(beast::error_code ec, std::size_t) {
    current_.clear();
    if (ec) {
      fail(ec, "ws write");
      writing_done();
      end();
      return;
    }
    ++core_->ws_sent;
    write_next();
  }

  void writing_done() {
    {
      std::lock_guard lk(q_mu_);
      writing_ = false;
      queue_.clear();
    }
    if (pending_close_ && open_ && !ended_ && !close_started_) {
      auto [code, reason] = *pending_close_;
      pending_close_.reset();
      close_timer_.cancel();
      close_started_ = true;
      close_frame(code, reason);
    }
  }

  void do_close(std::uint16_t code, const std::string& reason) {
    closing_ = true;
    start_close(code, reason);
  }

  // On the strand. A close frame cannot pass a write stuck behind a slow reader, so after 1 s
  // the socket is closed hard.
  void start_close(std::uint16_t code, std::string reason) {
    closing_ = true;
    if (ended_ || close_started_) return;
    bool busy;
    {
      std::lock_guard lk(q_mu_);
      queue_.clear();
      busy = writing_;
    }
    if (!open_ || busy) {
      // After the handshake, or after the write in flight (or 1 s: a stuck write is a dead peer).
      if (!pending_close_) pending_close_ = std::make_pair(code, std::move(reason));
      if (open_) {
        close_timer_.expires_after(std::chrono::seconds(1));
        close_timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
          if (!ec) self->hard_close();
        });
      }
      return;
    }
    close_started_ = true;
    close_frame(code, reason);
  }

  void close_frame(std::uint16_t code, const std::string& reason) {
    ws_.async_close(websocket::close_reason(static_cast<websocket::close_code>(code), reason),
                    beast::bind_front_handler(&WsSession::on_close, shared_from_this()));
    // The peer may never answer the close frame: give it 1 s.
    close_timer_.expires_after(std::chrono::seconds(1));
    close_timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (!ec) self->hard_close();
    });
  }

  void hard_close() {
    beast::error_code ec;
    beast::get_lowest_layer(ws_).socket().shutdown(tcp::socket::shutdown_both, ec);
    beast::get_lowest_layer(ws_).socket().close(ec);
  }

  void on_close(beast::error_code ec) {
    close_timer_.cancel();
    fail(ec, "ws close");
    end();
  }

  void end() {  // on the strand; once
    if (ended_) return;
    ended_ = true;
    closing_ = true;
    {
      std::lock_guard lk(q_mu_);
      queue_.clear();
    }
    --core_->ws_connections;
    {
      std::lock_guard lk(core_->reg_mu);
      core_->ws_sessions.erase(id_);
      auto it = core_->channels.find(accept_.channel);
      if (it != core_->channels.end()) {
        it->second.erase(id_);
        if (it->second.empty()) core_->channels.erase(it);
      }
      core_->reg_cv.notify_all();
    }
    if (entry_->route.on_close)
      asio::post(work_, [self = shared_from_this()] {
        try {
          self->entry_->route.on_close(self);
        } catch (const std::exception& e) {
          std::cerr << "reach.net: on_close failed: " << e.what() << "\n";
        }
      });
  }

  std::shared_ptr<Core> core_;  // first: destroyed last, after the I/O objects that need its contexts
  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer buffer_;
  http::request<http::empty_body> upgrade_;  // alive for the whole accept
  const WsEntry* entry_;
  Request req_;
  WsAccept accept_;
  std::uint64_t id_;
  beast::tcp_stream::executor_type ex_;  // the connection's strand
  asio::strand<asio::thread_pool::executor_type> work_;  // serialises the handlers of this connection
  asio::steady_timer close_timer_;

  std::mutex q_mu_;
  std::deque<Msg> queue_;     // waiting messages (the one being written is in current_)
  bool writing_ = false;      // under q_mu_: one async_write in flight
  bool open_ = false;         // under q_mu_ (written on the strand): handshake done
  std::string current_;
  std::atomic<bool> closing_{false};
  std::atomic<std::uint64_t> dropped_{0};
  bool ended_ = false, close_started_ = false;  // strand only
  static constexpr int kMaxInflight = 64;       // messages handed to workers, not yet handled
  int inflight_ = 0;                            // strand only
  bool read_paused_ = false;                    // strand only
  std::optional<std::pair<std::uint16_t, std::string>> pending_close_;
};

// ---------------------------------------------------------------------------------------------
// What a worker hands back to the connection: a response, or a file to stream.
struct Reply {
  Response response;
  std::optional<http::file_body::value_type> file;
  std::uint64_t file_size = 0;
};

class HttpSession : public std::enable_shared_from_this<HttpSession> {
public:
  HttpSession(tcp::socket&& socket, std::shared_ptr<Core> core)
      : core_(std::move(core)), stream_(std::move(socket)), ex_(stream_.get_executor()), id_(core_->next_id++) {
    beast::error_code ec;
    auto ep = stream_.socket().remote_endpoint(ec);
    if (!ec) remote_ = ep.address().to_string() + ":" + std::to_string(ep.port());
  }
  ~HttpSession() {
    if (!upgraded_) --core_->http_connections;
    std::lock_guard lk(core_->reg_mu);
    core_->http_sessions.erase(id_);
    core_->reg_cv.notify_all();
  }

  void start() {
    {
      std::lock_guard lk(core_->reg_mu);
      core_->http_sessions[id_] = weak_from_this();
    }
    asio::dispatch(ex_, beast::bind_front_handler(&HttpSession::do_read, shared_from_this()));
  }

  void shutdown() {
    asio::post(ex_, [self = shared_from_this()] {
      if (self->upgraded_) return;
      beast::error_code ec;
      self->stream_.socket().shutdown(tcp::socket::shutdown_both, ec);
      self->stream_.close();
    });
  }

private:
  enum class Kind { route, ws, upgrade_required, static_file, not_found, not_allowed, bad };

  void do_read() {
    if (core_->stopping) return close_now();
    hp_.emplace();
    hp_->header_limit(static_cast<std::uint32_t>(core_->config.limits.max_header_bytes));
    // The route's limit is applied once the header is known. (Not boost::none: Beast 1.74
    // compares Content-Length against the optional and an empty one always "exceeds".)
    hp_->body_limit(std::numeric_limits<std::uint64_t>::max());
    stream_.expires_after(seconds(core_->config.limits.http_idle_timeout_s));
    http::async_read_header(stream_, buffer_, *hp_,
                            beast::bind_front_handler(&HttpSession::on_header, shared_from_this()));
  }

  void on_header(beast::error_code ec, std::size_t) {
    if (ec == http::error::end_of_stream) return close_now();
    if (ec) {
      if (ec.category() == http::make_error_code(http::error::bad_target).category()) {
        close_after_ = true;
        Response r = ec == http::error::header_limit
                         ? error_response(431, "http.header_too_large", "request header too large")
                         : error_response(400, "http.bad_request", "malformed request: " + ec.message());
        return send(Reply{std::move(r), std::nullopt, 0});
      }
      fail(ec, "http read header");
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
    route_ = nullptr;
    ws_entry_ = nullptr;
    mount_ = nullptr;
    req_ = Request{};
    req_.method = std::string(h.method_string());
    req_.target = std::string(h.target());
    req_.remote = remote_;
    for (const auto& f : h) req_.headers.emplace_back(lower(std::string(f.name_string())), std::string(f.value()));

    auto target = detail::parse_target(req_.target);
    if (!target) {
      kind_ = Kind::bad;
    } else {
      req_.path = target->path;
      req_.query = std::move(target->query);
      classify(*target, websocket::is_upgrade(h));
    }
    if (kind_ == Kind::ws) return upgrade();

    std::int64_t limit = route_ ? route_->options.max_body_bytes : 64 * 1024;
    auto cl = hp_->content_length();
    if (cl && *cl > static_cast<std::uint64_t>(limit)) return too_large();

    if (route_ && route_->options.stream_body_to) {
      fp_.emplace(std::move(*hp_));
      hp_.reset();
      fp_->body_limit(static_cast<std::uint64_t>(limit));
      static std::atomic<std::uint64_t> n_uploads{0};
      upload_ = *route_->options.stream_body_to /
                ("upload-" + std::to_string(::getpid()) + "-" + std::to_string(id_) + "-" +
                 std::to_string(n_uploads++) + ".part");
      beast::error_code fec;
      fp_->get().body().open(upload_.c_str(), beast::file_mode::write_new, fec);
      if (fec) {
        std::cerr << "reach.net: cannot create " << upload_ << ": " << fec.message() << "\n";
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
          fail(ec, "http write 100-continue");
          return self->close_now();
        }
        self->read_body();
      });
      return;
    }
    read_body();
  }

  void read_body() {
    if (fp_) http::async_read(stream_, buffer_, *fp_, beast::bind_front_handler(&HttpSession::on_body, shared_from_this()));
    else http::async_read(stream_, buffer_, *sp_, beast::bind_front_handler(&HttpSession::on_body, shared_from_this()));
  }

  void classify(const detail::Target& t, bool is_upgrade) {
    for (const auto& w : core_->ws_routes) {
      std::map<std::string, std::string> params;
      if (detail::match_pattern(w.pattern, t.segments, params)) {
        ws_entry_ = &w;
        req_.params = std::move(params);
        kind_ = is_upgrade ? Kind::ws : Kind::upgrade_required;
        return;
      }
    }
    allow_.clear();
    for (const auto& r : core_->routes) {
      std::map<std::string, std::string> params;
      if (!detail::match_pattern(r.pattern, t.segments, params)) continue;
      if (r.method == req_.method) {
        route_ = &r;
        req_.params = std::move(params);
        kind_ = Kind::route;
        return;
      }
      if (allow_.find(r.method) == std::string::npos) allow_ += (allow_.empty() ? "" : ", ") + r.method;
    }
    if (!allow_.empty()) {
      kind_ = Kind::not_allowed;
      return;
    }
    for (const auto& m : core_->mounts) {
      if (!detail::under_prefix(m, t.path)) continue;
      bool excluded = false;
      for (const auto& x : m.exclude) excluded = excluded || t.path.rfind(x, 0) == 0;
      if (excluded) continue;
      if (req_.method == "GET" || req_.method == "HEAD") {
        mount_ = &m;
        kind_ = Kind::static_file;
      } else {
        allow_ = "GET, HEAD";
        kind_ = Kind::not_allowed;
      }
      return;
    }
    kind_ = Kind::not_found;
  }

  void too_large() {
    close_after_ = true;
    drain_after_ = true;  // the client may still be sending: read and discard before closing
    send(Reply{error_response(413, "http.body_too_large", "request body too large"), std::nullopt, 0});
  }

  void remove_upload() {
    if (upload_.empty()) return;
    if (fp_) {
      beast::error_code ec;
      fp_->get().body().file().close(ec);
    }
    std::error_code ec;
    fs::remove(upload_, ec);
    upload_.clear();
  }

  void on_body(beast::error_code ec, std::size_t) {
    if (ec == http::error::body_limit) {
      remove_upload();
      return too_large();
    }
    if (ec) {
      remove_upload();
      if (ec.category() == http::make_error_code(http::error::bad_target).category() &&
          ec != http::error::partial_message) {
        close_after_ = true;
        return send(Reply{error_response(400, "http.bad_request", "malformed request: " + ec.message()),
                          std::nullopt, 0});
      }
      fail(ec, "http read body");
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
  void dispatch() {
    auto self = shared_from_this();
    asio::post(*core_->pool, [self, req = std::move(req_), kind = kind_, route = route_, mount = mount_,
                              allow = allow_]() mutable {
      auto reply = std::make_shared<Reply>();
      switch (kind) {
        case Kind::route:
          if (req.body_file) {
            std::error_code ec;
            req.body_bytes = static_cast<std::int64_t>(fs::file_size(*req.body_file, ec));
          }
          reply->response = guarded([&] { return route->handler(req); });
          if (reply->response.body_file) open_body_file(*reply);
          break;
        case Kind::static_file:
          self->serve_static(*mount, req, *reply);
          break;
        case Kind::not_allowed:
          reply->response = error_response(405, "http.method_not_allowed",
                                           req.method + " is not allowed on " + req.path);
          reply->response.headers.emplace_back("Allow", allow);
          break;
        case Kind::upgrade_required:
          reply->response = error_response(426, "http.upgrade_required", req.path + " is a WebSocket endpoint");
          reply->response.headers.emplace_back("Upgrade", "websocket");
          break;
        case Kind::bad:
          reply->response = error_response(400, "http.bad_request", "malformed request target");
          break;
        default:
          reply->response = error_response(404, "http.not_found", "no resource at " + req.path);
      }
      asio::post(self->ex_, [self, reply] { self->send(std::move(*reply)); });
    });
    if (kind_ == Kind::bad) close_after_ = true;
  }

  static void open_body_file(Reply& reply) {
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

  void serve_static(const detail::StaticMount& m, const Request& req, Reply& reply) {
    auto hit = detail::resolve_static(m, req.path);
    if (hit) {
      http::file_body::value_type file;
      beast::error_code ec;
      file.open(hit->file.c_str(), beast::file_mode::scan, ec);
      if (!ec) {
        reply.file_size = file.size();
        reply.file = std::move(file);
        reply.response.content_type = detail::content_type_for(hit->file);
        if (hit->is_index) reply.response.headers.emplace_back("Cache-Control", "no-cache");
        return;
      }
    }
    reply.response = error_response(404, "http.not_found", "no file at " + req.path);
  }

  template <class Body> void finish(http::response<Body>& res, const Response& r) {
    res.result(static_cast<unsigned>(r.status));
    res.version(version_);
    res.set(http::field::server, "reach");
    res.set(http::field::content_type, r.content_type);
    for (const auto& [k, v] : r.headers) res.set(k, v);
    res.keep_alive(keep_alive_ && !close_after_ && !core_->stopping);
  }

  void send(Reply reply) {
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

  template <class Res> void write(std::shared_ptr<Res> res) {
    bool close = !res->keep_alive();
    http::async_write(stream_, *res, [self = shared_from_this(), res, close](beast::error_code ec, std::size_t) {
      if (ec) {
        fail(ec, "http write");
        return self->close_now();
      }
      if (self->drain_after_) return self->drain();
      if (close) return self->close_now();
      self->do_read();
    });
  }

  // After a refused body: stop sending, read and discard what the client still sends (up to
  // 5 s and 256 MB) so that it sees the response instead of a reset.
  void drain() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
    stream_.expires_after(std::chrono::seconds(5));
    drain_buf_.resize(64 * 1024);
    drain_some();
  }
  void drain_some() {
    stream_.async_read_some(asio::buffer(drain_buf_), [self = shared_from_this()](beast::error_code ec, std::size_t n) {
      self->drained_ += n;
      if (ec || self->drained_ > (256u << 20)) return self->close_now();
      self->drain_some();
    });
  }

  void close_now() {
    remove_upload();
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_both, ec);
    stream_.close();
  }

  void upgrade() {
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
    asio::post(*core_->pool, [self, req = req_, entry = ws_entry_]() mutable {
      auto acc = std::make_shared<WsAccept>();
      try {
        *acc = entry->route.on_upgrade ? entry->route.on_upgrade(req) : WsAccept{true, {}, "", "", ""};
      } catch (...) {
        acc->accept = false;
        acc->refusal = guarded([]() -> Response { throw; });
      }
      asio::post(self->ex_, [self, acc] { self->on_upgrade_decided(std::move(*acc)); });
    });
  }

  void on_upgrade_decided(WsAccept acc) {
    if (core_->stopping) return close_now();
    if (!acc.accept) {
      if (acc.refusal.status < 400)  // a refusal must read as one
        acc.refusal = error_response(403, "http.upgrade_refused", "the upgrade was refused");
      close_after_ = true;
      return send(Reply{std::move(acc.refusal), std::nullopt, 0});
    }
    // Echo the subprotocol only when the client offered it.
    if (!acc.subprotocol.empty()) {
      auto offered = req_.header("sec-websocket-protocol").value_or("");
      bool found = false;
      std::size_t start = 0;
      while (start <= offered.size()) {
        auto end = offered.find(',', start);
        if (end == std::string::npos) end = offered.size();
        std::string tok = offered.substr(start, end - start);
        tok.erase(0, tok.find_first_not_of(" \t"));
        tok.erase(tok.find_last_not_of(" \t") + 1);
        if (tok == acc.subprotocol) found = true;
        start = end + 1;
      }
      if (!found) acc.subprotocol.clear();
    }
    upgraded_ = true;
    --core_->http_connections;
    ++core_->ws_connections;
    core_->count_status(101);
    {
      std::lock_guard lk(core_->reg_mu);
      core_->http_sessions.erase(id_);
    }
    auto ws = std::make_shared<WsSession>(std::move(stream_), core_, ws_entry_, std::move(req_), std::move(acc),
                                          std::move(buffer_));
    ws->run(std::move(*upgrade_req_));
  }

  std::shared_ptr<Core> core_;  // first: destroyed last
  beast::tcp_stream stream_;
  beast::tcp_stream::executor_type ex_;  // the connection's strand (stream_ moves away on upgrade)
  beast::flat_buffer buffer_;
  std::uint64_t id_;
  std::string remote_;
  std::optional<http::request_parser<http::empty_body>> hp_;
  std::optional<http::request_parser<http::string_body>> sp_;
  std::optional<http::request_parser<http::file_body>> fp_;
  std::optional<http::request<http::empty_body>> upgrade_req_;
  Request req_;
  Kind kind_ = Kind::not_found;
  const RouteEntry* route_ = nullptr;
  const WsEntry* ws_entry_ = nullptr;
  const detail::StaticMount* mount_ = nullptr;
  std::string allow_;
  fs::path upload_;  // the partial upload, removed unless handed to the handler
  unsigned version_ = 11;
  bool keep_alive_ = true, head_ = false, close_after_ = false, drain_after_ = false, upgraded_ = false;
  std::vector<char> drain_buf_;
  std::size_t drained_ = 0;
};

}  // namespace

// ---------------------------------------------------------------------------------------------
struct Server::Impl {
  std::shared_ptr<Core> core = std::make_shared<Core>();
  std::unique_ptr<tcp::acceptor> acceptor;
  std::optional<asio::executor_work_guard<asio::io_context::executor_type>> work;
  std::vector<std::thread> io_threads;
  std::uint16_t port = 0;
  bool started = false, stopped = false;
  std::mutex stop_mu;

  void do_accept() {
    acceptor->async_accept(asio::make_strand(*core->ioc), [this](beast::error_code ec, tcp::socket socket) {
      if (ec) {
        fail(ec, "accept");
        if (ec == asio::error::operation_aborted || !acceptor->is_open()) return;
      } else if (core->stopping) {
        return;
      } else {
        auto open = core->http_connections.load() + core->ws_connections.load();
        if (open >= core->config.limits.max_connections) {
          beast::error_code cec;
          socket.close(cec);  // over the limit: closed at once
        } else {
          ++core->http_connections;
          std::make_shared<HttpSession>(std::move(socket), core)->start();
        }
      }
      do_accept();
    });
  }
};

Server::Server(ServerConfig config) : impl_(std::make_unique<Impl>()) {
  require_positive("n_io_threads", config.n_io_threads);
  require_positive("n_worker_threads", config.n_worker_threads);
  impl_->core->config = std::move(config);
}

Server::~Server() { stop(); }

static void require_not_started(bool started) {
  if (started) throw reach::Error("net.already_started", "routes are registered before start()");
}

void Server::route(const std::string& method, const std::string& pattern, Handler handler, RouteOptions options) {
  require_not_started(impl_->started);
  impl_->core->routes.push_back(RouteEntry{method, detail::split_pattern(pattern), std::move(handler), std::move(options)});
}

void Server::websocket(const std::string& pattern, WsRoute route) {
  require_not_started(impl_->started);
  impl_->core->ws_routes.push_back(WsEntry{detail::split_pattern(pattern), std::move(route)});
}

void Server::static_files(const std::string& prefix, const std::filesystem::path& root, const std::string& fallback,
                          const std::vector<std::string>& exclude) {
  require_not_started(impl_->started);
  std::string p = prefix;
  while (!p.empty() && p.back() == '/') p.pop_back();
  std::error_code ec;
  auto canon = fs::weakly_canonical(fs::absolute(root), ec);
  if (ec) throw reach::Error("net.static_root", "cannot resolve static root " + root.string() + ": " + ec.message());
  impl_->core->mounts.push_back(detail::StaticMount{p, canon, fallback, exclude});
}

void Server::start() {
  auto& im = *impl_;
  if (im.started) throw reach::Error("net.already_started", "the server was already started");
  const auto& cfg = im.core->config;
  auto& ioc = im.core->ioc;
  ioc = std::make_unique<IoContext>(cfg.n_io_threads);
  std::string where = cfg.bind_address + ":" + std::to_string(cfg.port);
  beast::error_code ec;
  auto addr = asio::ip::make_address(cfg.bind_address, ec);
  if (ec) throw reach::Error("net.bind_failed", "cannot bind " + where + ": " + ec.message());
  tcp::endpoint ep{addr, cfg.port};
  im.acceptor = std::make_unique<tcp::acceptor>(asio::make_strand(*ioc));
  auto check = [&](const char*) {
    if (ec) {
      beast::error_code ignored;
      im.acceptor->close(ignored);
      throw reach::Error("net.bind_failed", "cannot bind " + where + ": " + ec.message());
    }
  };
  im.acceptor->open(ep.protocol(), ec);
  check("open");
  im.acceptor->set_option(asio::socket_base::reuse_address(true), ec);
  check("reuse_address");
  im.acceptor->bind(ep, ec);
  check("bind");
  im.acceptor->listen(asio::socket_base::max_listen_connections, ec);
  check("listen");
  im.port = im.acceptor->local_endpoint().port();
  im.core->pool = std::make_unique<WorkerPool>(static_cast<std::size_t>(cfg.n_worker_threads));
  im.work.emplace(ioc->get_executor());
  im.started = true;
  im.do_accept();
  for (int i = 0; i < cfg.n_io_threads; ++i) im.io_threads.emplace_back([c = ioc.get()] { c->run(); });
}

void Server::stop() {
  auto& im = *impl_;
  std::lock_guard lk(im.stop_mu);
  if (!im.started || im.stopped) return;
  im.stopped = true;
  auto& core = *im.core;
  core.stopping = true;
  asio::post(im.acceptor->get_executor(), [&im] {
    beast::error_code ec;
    im.acceptor->close(ec);
  });
  std::vector<std::shared_ptr<HttpSession>> https;
  std::vector<std::shared_ptr<WsSession>> wss;
  {
    std::lock_guard rl(core.reg_mu);
    for (auto& [id, w] : core.http_sessions)
      if (auto s = w.lock()) https.push_back(s);
    for (auto& [id, w] : core.ws_sessions)
      if (auto s = w.lock()) wss.push_back(s);
  }
  for (auto& s : https) s->shutdown();
  for (auto& s : wss) s->shutdown();
  https.clear();
  wss.clear();
  // Give the close handshakes up to 1.5 s, then stop the io_context regardless.
  {
    std::unique_lock rl(core.reg_mu);
    core.reg_cv.wait_for(rl, std::chrono::milliseconds(1500),
                         [&] { return core.http_sessions.empty() && core.ws_sessions.empty(); });
  }
  im.work.reset();
  core.ioc->stop();
  for (auto& t : im.io_threads) t.join();
  im.io_threads.clear();
  core.pool->join();  // running handlers finish; their replies go nowhere
  core.dead = true;
  im.acceptor.reset();
  // Abandoned handlers (and the sessions only they hold) are destroyed now; the contexts
  // themselves live on in Core until the last session the application holds is gone.
  core.ioc->drop_handlers();
  core.pool->drop_handlers();
}

std::uint16_t Server::port() const { return impl_->port; }

int Server::publish(const std::string& channel, const std::string& text, Priority priority) {
  auto& core = *impl_->core;
  std::vector<std::shared_ptr<WsSession>> targets;
  {
    std::lock_guard lk(core.reg_mu);
    auto it = core.channels.find(channel);
    if (it == core.channels.end()) return 0;
    for (auto& [id, w] : it->second)
      if (auto s = w.lock()) targets.push_back(std::move(s));
  }
  int n = 0;
  for (auto& s : targets) n += s->enqueue(text, priority) ? 1 : 0;
  return n;
}

int Server::channel_size(const std::string& channel) const {
  auto& core = *impl_->core;
  std::lock_guard lk(core.reg_mu);
  auto it = core.channels.find(channel);
  return it == core.channels.end() ? 0 : static_cast<int>(it->second.size());
}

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
