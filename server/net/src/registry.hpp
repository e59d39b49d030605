#pragma once
// Who is connected: the HTTP and WebSocket sessions by id, and the channels publish() fans out
// to. Sessions are held weakly, so the registry never keeps one alive; a session leaves in
// its end or its destructor, whichever comes first. stop() takes everyone from here to close
// them, then waits until they have all left.
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "reach/net/server.hpp"

namespace reach::net::detail {

class HttpSession;
class WsSession;

class Registry {
public:
  void add_http(std::uint64_t id, std::weak_ptr<HttpSession> session);
  void remove_http(std::uint64_t id);  // wakes wait_empty()
  // Joins the session to its channel in the same step: publish() sees it in both or neither.
  void add_ws(std::uint64_t id, const std::string& channel, std::weak_ptr<WsSession> session);
  void remove_ws(std::uint64_t id, const std::string& channel);  // wakes wait_empty()

  // Queues text on every live session of the channel; returns how many queued it. The
  // sessions are queued to outside the lock, so a slow one never holds up registrations.
  int publish(const std::string& channel, const std::string& text, Priority priority) const;
  int channel_size(const std::string& channel) const;

  struct Sessions {
    std::vector<std::shared_ptr<HttpSession>> http;
    std::vector<std::shared_ptr<WsSession>> ws;
  };
  Sessions live() const;
  // True when every session has left within limit.
  bool wait_empty(std::chrono::milliseconds limit);

private:
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::map<std::uint64_t, std::weak_ptr<HttpSession>> http_;
  std::map<std::uint64_t, std::weak_ptr<WsSession>> ws_;
  std::map<std::string, std::map<std::uint64_t, std::weak_ptr<WsSession>>> channels_;
};

}  // namespace reach::net::detail
