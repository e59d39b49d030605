#pragma once
// One WebSocket connection after its upgrade was accepted: the handshake, the read loop (each
// message handed to a worker, in order), the bounded send queue, pings and the idle timeout,
// and the close (a close frame, or a hard close when the peer does not take one).
//
// Threads: everything but send()/close()/enqueue() runs on the connection's strand. Those three
// are called from any thread: they touch the queue under q_mu_ and post the rest to the strand,
// so publish() learns at once whether a message was queued and a slow client is counted the
// moment it falls behind. Only the strand writes, one async_write at a time.
#include <atomic>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>

#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/asio/thread_pool.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include "core.hpp"
#include "reach/net/server.hpp"
#include "router.hpp"

namespace reach::net::detail {

class WsSession : public WsConnection, public std::enable_shared_from_this<WsSession> {
public:
  // The stream and the bytes already read past the upgrade request come from the HttpSession.
  WsSession(beast::tcp_stream&& stream, std::shared_ptr<Core> core, const WsEntry* entry, Request req,
            WsAccept accept, beast::flat_buffer&& leftover);
  ~WsSession() override;

  std::uint64_t id() const override { return id_; }
  const std::string& channel() const override { return accept_.channel; }
  const std::string& role() const override { return accept_.role; }
  const Request& upgrade_request() const override { return req_; }
  std::uint64_t dropped() const override { return dropped_.load(); }
  void send(std::string text, Priority priority) override { enqueue(std::move(text), priority); }
  void close(std::uint16_t code, const std::string& reason) override;

  // Queues text; false when the connection is closing or was closed for falling behind, or
  // when a droppable message finds the queue full of reliable ones.
  bool enqueue(std::string text, Priority priority);

  // Completes the handshake the HttpSession read; on the connection's strand.
  void run(beast::http::request<beast::http::empty_body> upgrade);

  // stop(): a close frame 1001.
  void shutdown();

private:
  struct Msg {
    std::string text;
    Priority priority;
  };

  void on_accept(beast::error_code ec);
  void do_read();
  void on_read(beast::error_code ec, std::size_t);
  void message_done();
  void write_next();
  void on_write(beast::error_code ec, std::size_t);
  void writing_done();
  void do_close(std::uint16_t code, const std::string& reason);
  void start_close(std::uint16_t code, std::string reason);
  void close_frame(std::uint16_t code, const std::string& reason);
  void hard_close();
  void on_close(beast::error_code ec);
  void end();
  // Calls an application callback (on a worker); what it throws is logged under event.
  template <class F> void call_app(const char* event, F&& f) const;

  std::shared_ptr<Core> core_;  // first: destroyed last, after the I/O objects that need its contexts
  beast::websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer buffer_;
  beast::http::request<beast::http::empty_body> upgrade_;  // alive for the whole accept
  const WsEntry* entry_;
  Request req_;
  WsAccept accept_;
  std::uint64_t id_;
  beast::tcp_stream::executor_type ex_;                  // the connection's strand
  asio::strand<asio::thread_pool::executor_type> work_;  // serialises the handlers of this connection
  asio::steady_timer close_timer_;

  std::mutex q_mu_;
  std::deque<Msg> queue_;     // waiting messages (the one being written is in current_)
  bool writing_ = false;      // under q_mu_: one async_write in flight
  bool open_ = false;         // under q_mu_ (written on the strand): handshake done
  std::string current_;       // strand only
  std::atomic<bool> closing_{false};
  std::atomic<std::uint64_t> dropped_{0};
  bool ended_ = false, close_started_ = false;  // strand only
  static constexpr int kMaxInflight = 64;       // messages handed to workers, not yet handled
  int inflight_ = 0;                            // strand only
  bool read_paused_ = false;                    // strand only
  std::optional<std::pair<std::uint16_t, std::string>> pending_close_;  // strand only
};

}  // namespace reach::net::detail
