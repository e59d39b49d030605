#pragma once
// The HTTP + WebSocket server (Boost.Beast inside, none of it in this header). It knows
// nothing of the domain: routes map (method, path pattern) to handlers; WebSocket routes accept
// or refuse an upgrade and join the connection to a channel; publish() fans a message out to a
// channel's connections.
//
// Threads: n_io_threads run the io_context, every connection on its own strand, one write in
// flight per WebSocket. Handlers (REST and WebSocket messages) run on a separate pool of
// n_worker_threads, never on an I/O thread, so a slow handler (SQLite, file I/O) never stalls
// the network. Every error the server itself produces has the product's shape:
//   {"error": {"code": "http.<reason>", "message": "...", "field": null}}
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace reach::net {

struct Request {
  std::string method;                              // "GET", "POST", ...
  std::string target;                              // as received: path and query
  std::string path;                                // percent-decoded, without the query
  std::map<std::string, std::string> query;        // decoded; a repeated key keeps the last
  std::map<std::string, std::string> params;       // from the route pattern, e.g. {"id": "12"}
  std::vector<std::pair<std::string, std::string>> headers;  // names lower-case
  std::string body;                                // empty when the route streams to a file
  std::optional<std::filesystem::path> body_file;  // RouteOptions::stream_body_to
  std::int64_t body_bytes = 0;
  std::string remote;                              // "ip:port"

  std::optional<std::string> header(const std::string& lower_case_name) const;
};

struct Response {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;  // extra headers
  // When set, this file is the body, streamed from disk (body is ignored). With
  // remove_body_file the server unlinks it once opened: a file made for this one response
  // leaves nothing behind, whether or not the client reads it to the end.
  std::optional<std::filesystem::path> body_file;
  bool remove_body_file = false;
};

// The product's error body: {"error": {"code", "message", "field"}} (field null when empty).
Response error_response(int status, const std::string& code, const std::string& message,
                        const std::string& field = "");

using Handler = std::function<Response(const Request&)>;

struct RouteOptions {
  std::int64_t max_body_bytes = 1 << 20;           // larger: 413 http.body_too_large
  // When set, the body is streamed into a new file in this directory (never held in memory)
  // and Request::body_file names it; the handler owns the file afterwards.
  std::optional<std::filesystem::path> stream_body_to;
};

// ---------------------------------------------------------------------------------------------
// WebSocket.
enum class Priority {
  droppable,  // a newer one supersedes it (state, arm frames): dropped first when the queue is full
  reliable,   // never dropped (trial, alert, error, step); a client that falls this far behind is closed
};

class WsConnection {
public:
  virtual ~WsConnection() = default;
  virtual std::uint64_t id() const = 0;
  virtual const std::string& channel() const = 0;
  virtual const std::string& role() const = 0;      // what the upgrade handler said
  virtual const Request& upgrade_request() const = 0;
  virtual void send(std::string text, Priority priority) = 0;  // thread-safe, never blocks
  virtual void close(std::uint16_t code, const std::string& reason) = 0;  // thread-safe
  virtual std::uint64_t dropped() const = 0;        // droppable messages dropped so far
};

struct WsAccept {
  bool accept = false;
  Response refusal;            // when not accepted: sent as the HTTP response (401/403/404...)
  std::string channel;         // e.g. "session/12"
  std::string role;            // e.g. "operator"
  std::string subprotocol;     // echoed back when the client offered one (token-as-subprotocol)
  // Sent (reliable, in order) before the connection joins its channel, so nothing published
  // on the channel can overtake them (e.g. the hello).
  std::vector<std::string> greeting;
};

struct WsRoute {
  std::function<WsAccept(const Request&)> on_upgrade;  // runs on a worker thread
  std::function<void(const std::shared_ptr<WsConnection>&)> on_open;
  std::function<void(const std::shared_ptr<WsConnection>&, const std::string& text)> on_message;
  // Binary frames (e.g. the EEG stream); without it a binary frame closes the connection (1003).
  // Runs like on_message: on a worker, in order with the connection's text messages.
  std::function<void(const std::shared_ptr<WsConnection>&, const std::string& bytes)> on_binary;
  std::function<void(const std::shared_ptr<WsConnection>&)> on_close;
};

// ---------------------------------------------------------------------------------------------
struct ServerLimits {
  std::int64_t max_header_bytes = 16 * 1024;
  double http_idle_timeout_s = 30.0;     // keep-alive connection without a request: closed
  double http_read_timeout_s = 30.0;     // a request (headers + body) must arrive within this
  std::int64_t ws_max_message_bytes = 64 * 1024;
  double ws_idle_timeout_s = 30.0;       // no frame or pong for this long: closed (pings keep it alive)
  int ws_send_queue = 256;               // messages queued per connection
  int max_connections = 1024;            // beyond: accepted and closed at once
  // Origins allowed to open WebSockets besides the server's own (the Host header's origin).
  // A request without Origin (a script, not a browser) is allowed.
  std::vector<std::string> allowed_origins;
};

struct ServerConfig {
  std::string bind_address = "127.0.0.1";
  std::uint16_t port = 8080;             // 0: pick a free port (see Server::port())
  int n_io_threads = 1;
  int n_worker_threads = 2;
  ServerLimits limits;
  // Where the server's own messages go: I/O errors other than a peer leaving (level
  // "warning"), handlers that threw something other than a reach::Error, failed accepts and
  // uploads (level "error"). event names what failed ("net.handler_failed",
  // "net.ws_read_failed", ...). Called from I/O and worker threads at once, so it must be
  // thread-safe; what it throws is ignored. Empty: one line on stderr per message.
  std::function<void(const std::string& level, const std::string& event, const std::string& message)> log;
};

struct ServerStats {
  std::int64_t http_connections = 0;     // open now
  std::int64_t ws_connections = 0;       // open now
  std::int64_t requests_total = 0;
  std::map<int, std::int64_t> responses_by_status;
  std::int64_t ws_messages_sent = 0;
  std::int64_t ws_messages_dropped = 0;  // droppable frames dropped for slow clients
  std::int64_t ws_slow_closed = 0;       // connections closed for falling behind on reliable ones
  std::int64_t ws_queue_peak = 0;        // the longest send queue seen (bounded by ws_send_queue)
};

class Server {
public:
  explicit Server(ServerConfig config);
  ~Server();  // stop()
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Patterns: literal segments and {name} segments, e.g. "/api/v1/subjects/{id}/models".
  // An unknown path → 404 http.not_found; a known path with another method → 405
  // http.method_not_allowed. Register before start().
  void route(const std::string& method, const std::string& pattern, Handler handler, RouteOptions options = {});
  void websocket(const std::string& pattern, WsRoute route);
  // Files under root for GET paths below prefix (index.html for a directory; unknown paths
  // under prefix that have no extension get fallback, e.g. "index.html", for client routing).
  // Never serves outside root (dot segments, encoded ones, symlinks out of root: 404).
  // Paths under an exclude prefix (e.g. "/api/") are never served by it: an unknown API path
  // stays a JSON 404 instead of the client's index.html.
  void static_files(const std::string& prefix, const std::filesystem::path& root,
                    const std::string& fallback = "index.html", const std::vector<std::string>& exclude = {});

  void start();                 // binds (throws reach::Error "net.bind_failed" naming the address)
  void stop();                  // closes the listener and every connection, joins the threads
  std::uint16_t port() const;   // the bound port (after start)

  // Sends text to every connection of the channel (thread-safe). Returns how many got it queued.
  int publish(const std::string& channel, const std::string& text, Priority priority);
  int channel_size(const std::string& channel) const;
  ServerStats stats() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace reach::net
