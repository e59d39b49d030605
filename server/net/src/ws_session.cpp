#include "ws_session.hpp"

#include <algorithm>
#include <chrono>
#include <exception>

#include <boost/asio/bind_executor.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>

namespace reach::net::detail {

namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

WsSession::WsSession(beast::tcp_stream&& stream, std::shared_ptr<Core> core, const WsEntry* entry, Request req,
                     WsAccept accept, beast::flat_buffer&& leftover)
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

// A session that never ended (its handlers dropped by stop()) leaves the registry here.
WsSession::~WsSession() { core_->registry.remove_ws(id_, accept_.channel); }

void WsSession::close(std::uint16_t code, const std::string& reason) {
  if (core_->dead) return;
  asio::post(ex_, [self = shared_from_this(), code, reason] { self->do_close(code, reason); });
}

void WsSession::shutdown() { close(websocket::close_code::going_away, "server stopping"); }

template <class F> void WsSession::call_app(const char* event, F&& f) const {
  try {
    f();
  } catch (const std::exception& e) {
    core_->log("error", event, e.what());
  }
}

bool WsSession::enqueue(std::string text, Priority priority) {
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

void WsSession::run(http::request<http::empty_body> upgrade) {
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

void WsSession::on_accept(beast::error_code ec) {
  if (ec) {
    core_->fail(ec, "net.ws_accept_failed");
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
  core_->registry.add_ws(id_, accept_.channel, weak_from_this());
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
      self->call_app("net.on_open_failed", [&] { self->entry_->route.on_open(self); });
    });
  do_read();
}

void WsSession::do_read() {
  ws_.async_read(buffer_, beast::bind_front_handler(&WsSession::on_read, shared_from_this()));
}

void WsSession::on_read(beast::error_code ec, std::size_t) {
  if (ec) {
    core_->fail(ec, "net.ws_read_failed");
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
      if (binary) self->call_app("net.on_binary_failed", [&] { self->entry_->route.on_binary(self, text); });
      else self->call_app("net.on_message_failed", [&] { self->entry_->route.on_message(self, text); });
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

void WsSession::message_done() {  // on the strand
  --inflight_;
  if (read_paused_ && inflight_ <= kMaxInflight / 2 && !ended_) {
    read_paused_ = false;
    do_read();
  }
}

void WsSession::write_next() {  // on the strand, writing_ is true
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

void WsSession::on_write(beast::error_code ec, std::size_t) {
  current_.clear();
  if (ec) {
    core_->fail(ec, "net.ws_write_failed");
    writing_done();
    end();
    return;
  }
  ++core_->ws_sent;
  write_next();
}

void WsSession::writing_done() {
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

void WsSession::do_close(std::uint16_t code, const std::string& reason) {
  closing_ = true;
  start_close(code, reason);
}

// On the strand. A close frame cannot pass a write stuck behind a slow reader, so after 1 s
// the socket is closed hard.
void WsSession::start_close(std::uint16_t code, std::string reason) {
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

void WsSession::close_frame(std::uint16_t code, const std::string& reason) {
  ws_.async_close(websocket::close_reason(static_cast<websocket::close_code>(code), reason),
                  beast::bind_front_handler(&WsSession::on_close, shared_from_this()));
  // The peer may never answer the close frame: give it 1 s.
  close_timer_.expires_after(std::chrono::seconds(1));
  close_timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
    if (!ec) self->hard_close();
  });
}

void WsSession::hard_close() {
  beast::error_code ec;
  beast::get_lowest_layer(ws_).socket().shutdown(tcp::socket::shutdown_both, ec);
  beast::get_lowest_layer(ws_).socket().close(ec);
}

void WsSession::on_close(beast::error_code ec) {
  close_timer_.cancel();
  core_->fail(ec, "net.ws_close_failed");
  end();
}

void WsSession::end() {  // on the strand; once
  if (ended_) return;
  ended_ = true;
  closing_ = true;
  {
    std::lock_guard lk(q_mu_);
    queue_.clear();
  }
  --core_->ws_connections;
  core_->registry.remove_ws(id_, accept_.channel);
  if (entry_->route.on_close)
    asio::post(work_, [self = shared_from_this()] {
      self->call_app("net.on_close_failed", [&] { self->entry_->route.on_close(self); });
    });
}

}  // namespace reach::net::detail
