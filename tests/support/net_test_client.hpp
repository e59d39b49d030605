#pragma once
// A blocking HTTP / WebSocket client for tests against a reach::net::Server on 127.0.0.1.
// Every call has a timeout, so a broken server fails a test instead of hanging it.
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "reach/net/server.hpp"

namespace reach::net::test {

// A server configuration on loopback and a port the system picks.
inline ServerConfig local_config() {
  ServerConfig c;
  c.port = 0;
  return c;
}

using Headers = std::vector<std::pair<std::string, std::string>>;

struct HttpResult {
  int status = 0;                              // 0: no response (connection failed or closed)
  std::map<std::string, std::string> headers;  // names lower-case
  std::string body;
  std::string error;                           // transport error, if any
  std::string header(const std::string& lower_case_name) const;
};

// One keep-alive connection; reconnects when the server closed it.
class HttpClient {
public:
  explicit HttpClient(std::uint16_t port, double timeout_s = 10.0);
  ~HttpClient();
  // Header {"transfer-encoding", "chunked"} sends the body chunked.
  HttpResult request(const std::string& method, const std::string& target, const std::string& body = "",
                     const Headers& headers = {});
  int connects() const;  // TCP connections opened so far (1 after keep-alive requests)

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// A fresh connection per call.
HttpResult http(std::uint16_t port, const std::string& method, const std::string& target,
                const std::string& body = "", const Headers& headers = {});

// Sends bytes as they are and returns everything the server sends until it closes (or timeout).
std::string raw_exchange(std::uint16_t port, const std::string& bytes, double timeout_s = 5.0);

struct WsOptions {
  Headers headers;                 // extra handshake headers (Origin, Authorization...)
  std::string subprotocol;         // offered in Sec-WebSocket-Protocol when not empty
  int receive_buffer_bytes = 0;    // SO_RCVBUF when > 0 (a small one makes a slow reader)
  double timeout_s = 10.0;         // connect + handshake
};

class WsClient {
public:
  // Connects and performs the handshake; on refusal accepted() is false and response() is
  // the server's HTTP answer.
  static WsClient connect(std::uint16_t port, const std::string& target, const WsOptions& options = {});
  WsClient(WsClient&&) noexcept;
  WsClient& operator=(WsClient&&) noexcept;
  ~WsClient();

  bool accepted() const;
  const HttpResult& response() const;  // the handshake response (101 or the refusal)
  void send(const std::string& text);
  void send_binary(const std::string& data);
  // The next text message, or nullopt on timeout or once the connection is closed.
  std::optional<std::string> receive(double timeout_s = 5.0);
  bool closed() const;
  int close_code() const;  // the server's close code once closed (0 when none was received)
  void close(std::uint16_t code = 1000);

private:
  WsClient();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace reach::net::test
