#include "registry.hpp"

#include "http_session.hpp"
#include "ws_session.hpp"

namespace reach::net::detail {

void Registry::add_http(std::uint64_t id, std::weak_ptr<HttpSession> session) {
  std::lock_guard lk(mu_);
  http_[id] = std::move(session);
}

void Registry::remove_http(std::uint64_t id) {
  std::lock_guard lk(mu_);
  http_.erase(id);
  cv_.notify_all();
}

void Registry::add_ws(std::uint64_t id, const std::string& channel, std::weak_ptr<WsSession> session) {
  std::lock_guard lk(mu_);
  ws_[id] = session;
  channels_[channel][id] = std::move(session);
}

void Registry::remove_ws(std::uint64_t id, const std::string& channel) {
  std::lock_guard lk(mu_);
  ws_.erase(id);
  auto it = channels_.find(channel);
  if (it != channels_.end()) {
    it->second.erase(id);
    if (it->second.empty()) channels_.erase(it);
  }
  cv_.notify_all();
}

int Registry::publish(const std::string& channel, const std::string& text, Priority priority) const {
  // Declared before the lock: when the last owner of a session is this vector, the session's
  // destructor (which takes the lock) runs after the lock is released.
  std::vector<std::shared_ptr<WsSession>> targets;
  {
    std::lock_guard lk(mu_);
    auto it = channels_.find(channel);
    if (it == channels_.end()) return 0;
    for (const auto& [id, w] : it->second)
      if (auto s = w.lock()) targets.push_back(std::move(s));
  }
  int n = 0;
  for (auto& s : targets) n += s->enqueue(text, priority) ? 1 : 0;
  return n;
}

int Registry::channel_size(const std::string& channel) const {
  std::lock_guard lk(mu_);
  auto it = channels_.find(channel);
  return it == channels_.end() ? 0 : static_cast<int>(it->second.size());
}

Registry::Sessions Registry::live() const {
  Sessions out;
  std::lock_guard lk(mu_);
  for (const auto& [id, w] : http_)
    if (auto s = w.lock()) out.http.push_back(std::move(s));
  for (const auto& [id, w] : ws_)
    if (auto s = w.lock()) out.ws.push_back(std::move(s));
  return out;
}

bool Registry::wait_empty(std::chrono::milliseconds limit) {
  std::unique_lock lk(mu_);
  return cv_.wait_for(lk, limit, [&] { return http_.empty() && ws_.empty(); });
}

}  // namespace reach::net::detail
