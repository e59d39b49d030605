// reach::net WebSockets over real sockets on 127.0.0.1: upgrade decisions, channels, limits,
// slow consumers, ordering, shutdown.
#include <atomic>
#include <iostream>
#include <chrono>
#include <mutex>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "net_test_client.hpp"
#include "reach/net/server.hpp"

using namespace reach::net;
using reach::net::test::local_config;
using reach::net::test::WsClient;
using reach::net::test::WsOptions;
using json = nlohmann::json;
using namespace std::chrono_literals;

namespace {

// tag + i + pad, built stepwise (GCC 12 warns falsely on a chain of operator+).
std::string frame(const char* tag, int i, const std::string& pad = "") {
  std::string s = tag;
  s += std::to_string(i);
  s += pad;
  return s;
}

// Accepts /ws/session/{id}?role=...; refuses a missing role with 401; token= becomes the
// subprotocol to echo.
WsRoute session_route(std::function<void(const std::shared_ptr<WsConnection>&, const std::string&)> on_message = {}) {
  WsRoute r;
  r.on_upgrade = [](const Request& req) {
    WsAccept a;
    auto role = req.query.find("role");
    if (role == req.query.end()) {
      a.refusal = error_response(401, "auth.unauthorized", "a role is required");
      return a;
    }
    a.accept = true;
    a.channel = "session/" + req.params.at("id");
    a.role = role->second;
    if (auto sub = req.header("sec-websocket-protocol")) a.subprotocol = "token.abc";
    return a;
  };
  r.on_message = std::move(on_message);
  return r;
}

bool wait_for(const std::function<bool()>& pred, std::chrono::milliseconds limit = 3000ms) {
  auto deadline = std::chrono::steady_clock::now() + limit;
  while (!pred()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(2ms);
  }
  return true;
}

}  // namespace

TEST(NetWs, Accept_JoinsChannelWithRoleAndEchoes) {
  Server s(local_config());
  std::mutex mu;
  std::string seen_channel, seen_role, seen_path;
  auto route = session_route([](const std::shared_ptr<WsConnection>& c, const std::string& text) {
    c->send(c->role() + ":" + text, Priority::reliable);
  });
  route.on_open = [&](const std::shared_ptr<WsConnection>& c) {
    std::lock_guard lk(mu);
    seen_channel = c->channel();
    seen_role = c->role();
    seen_path = c->upgrade_request().path;
  };
  s.websocket("/ws/session/{id}", route);
  s.start();
  auto c = WsClient::connect(s.port(), "/ws/session/12?role=operator");
  ASSERT_TRUE(c.accepted()) << c.response().status << " " << c.response().error;
  EXPECT_EQ(c.response().status, 101);
  ASSERT_TRUE(wait_for([&] { return s.channel_size("session/12") == 1; }));
  c.send("hello");
  EXPECT_EQ(c.receive(), "operator:hello");
  {
    std::lock_guard lk(mu);
    EXPECT_EQ(seen_channel, "session/12");
    EXPECT_EQ(seen_role, "operator");
    EXPECT_EQ(seen_path, "/ws/session/12");
  }
  EXPECT_EQ(s.stats().ws_connections, 1);
  c.close();
  EXPECT_TRUE(wait_for([&] { return s.channel_size("session/12") == 0 && s.stats().ws_connections == 0; }));
}

TEST(NetWs, Refusal_IsSentAsHttpResponse) {
  Server s(local_config());
  s.websocket("/ws/session/{id}", session_route());
  s.start();
  auto c = WsClient::connect(s.port(), "/ws/session/12");
  EXPECT_FALSE(c.accepted());
  EXPECT_EQ(c.response().status, 401);
  EXPECT_EQ(json::parse(c.response().body)["error"]["code"], "auth.unauthorized");
  EXPECT_EQ(s.channel_size("session/12"), 0);
}

TEST(NetWs, PlainGetOnWebSocketPath_Is426) {
  Server s(local_config());
  s.websocket("/ws/session/{id}", session_route());
  s.start();
  auto r = test::http(s.port(), "GET", "/ws/session/1?role=a");
  EXPECT_EQ(r.status, 426);
  EXPECT_EQ(json::parse(r.body)["error"]["code"], "http.upgrade_required");
}

TEST(NetWs, Subprotocol_IsEchoedWhenOffered) {
  Server s(local_config());
  s.websocket("/ws/session/{id}", session_route());
  s.start();
  WsOptions o;
  o.subprotocol = "reach.v1, token.abc";
  auto c = WsClient::connect(s.port(), "/ws/session/1?role=viewer", o);
  ASSERT_TRUE(c.accepted());
  EXPECT_EQ(c.response().header("sec-websocket-protocol"), "token.abc");
  auto plain = WsClient::connect(s.port(), "/ws/session/1?role=viewer");
  ASSERT_TRUE(plain.accepted());
  EXPECT_EQ(plain.response().header("sec-websocket-protocol"), "");
}

TEST(NetWs, ForeignOrigin_IsRefusedWith403) {
  auto cfg = local_config();
  cfg.limits.allowed_origins = {"http://localhost:5173"};
  Server s(cfg);
  std::atomic<int> upgrades{0};
  auto route = session_route();
  auto inner = route.on_upgrade;
  route.on_upgrade = [&, inner](const Request& r) { ++upgrades; return inner(r); };
  s.websocket("/ws/session/{id}", route);
  s.start();
  WsOptions evil;
  evil.headers = {{"Origin", "http://evil.example"}};
  auto c = WsClient::connect(s.port(), "/ws/session/1?role=viewer", evil);
  EXPECT_FALSE(c.accepted());
  EXPECT_EQ(c.response().status, 403);
  EXPECT_EQ(json::parse(c.response().body)["error"]["code"], "http.origin_not_allowed");
  EXPECT_EQ(upgrades, 0) << "on_upgrade ran before the origin check";
  WsOptions own;
  own.headers = {{"Origin", "http://127.0.0.1:" + std::to_string(s.port())}};
  EXPECT_TRUE(WsClient::connect(s.port(), "/ws/session/1?role=viewer", own).accepted());
  WsOptions listed;
  listed.headers = {{"Origin", "http://localhost:5173"}};
  EXPECT_TRUE(WsClient::connect(s.port(), "/ws/session/1?role=viewer", listed).accepted());
  EXPECT_TRUE(WsClient::connect(s.port(), "/ws/session/1?role=viewer").accepted());  // no Origin: a script
}

TEST(NetWs, Publish_ReachesEveryConnectionOfTheChannelOnly) {
  Server s(local_config());
  s.websocket("/ws/session/{id}", session_route());
  s.start();
  std::vector<WsClient> a;
  for (int i = 0; i < 3; ++i) a.push_back(WsClient::connect(s.port(), "/ws/session/1?role=viewer"));
  auto b = WsClient::connect(s.port(), "/ws/session/2?role=viewer");
  ASSERT_TRUE(wait_for([&] { return s.channel_size("session/1") == 3 && s.channel_size("session/2") == 1; }));
  EXPECT_EQ(s.publish("session/1", "{\"type\":\"state\"}", Priority::droppable), 3);
  for (auto& c : a) EXPECT_EQ(c.receive(), "{\"type\":\"state\"}");
  EXPECT_EQ(b.receive(0.3), std::nullopt);
  EXPECT_EQ(s.publish("session/2", "for b", Priority::reliable), 1);
  EXPECT_EQ(b.receive(), "for b");
  EXPECT_EQ(s.publish("session/none", "x", Priority::reliable), 0);
  EXPECT_TRUE(wait_for([&] { return s.stats().ws_messages_sent == 4; }));
}

TEST(NetWs, MessageOverLimit_ClosesWith1009) {
  auto cfg = local_config();
  cfg.limits.ws_max_message_bytes = 1024;
  Server s(cfg);
  std::atomic<int> messages{0};
  s.websocket("/ws/session/{id}", session_route([&](auto&, const std::string&) { ++messages; }));
  s.start();
  auto c = WsClient::connect(s.port(), "/ws/session/1?role=viewer");
  ASSERT_TRUE(c.accepted());
  c.send(std::string(1000, 'a'));
  c.send(std::string(2048, 'a'));
  EXPECT_EQ(c.receive(), std::nullopt);
  EXPECT_TRUE(c.closed());
  EXPECT_EQ(c.close_code(), 1009);
  EXPECT_EQ(messages, 1);
  EXPECT_TRUE(wait_for([&] { return s.channel_size("session/1") == 0; }));
}

// A message handler that throws, and a client breaking the protocol, reach ServerConfig::log.
TEST(NetWs, LogSink_GetsHandlerFailuresAndProtocolErrors) {
  std::mutex mu;
  std::vector<std::vector<std::string>> logged;
  auto cfg = local_config();
  cfg.limits.ws_max_message_bytes = 1024;
  cfg.log = [&](const std::string& level, const std::string& event, const std::string& message) {
    std::lock_guard lk(mu);
    logged.push_back({level, event, message});
  };
  Server s(cfg);
  s.websocket("/ws/session/{id}", session_route([](auto&, const std::string& t) {
    if (t == "throw") throw std::runtime_error("bad message");
  }));
  s.start();
  auto c = WsClient::connect(s.port(), "/ws/session/1?role=viewer");
  ASSERT_TRUE(c.accepted());
  c.send("throw");
  ASSERT_TRUE(wait_for([&] { std::lock_guard lk(mu); return logged.size() == 1; }));
  c.send(std::string(2048, 'a'));
  EXPECT_EQ(c.receive(), std::nullopt);
  EXPECT_EQ(c.close_code(), 1009);
  ASSERT_TRUE(wait_for([&] { std::lock_guard lk(mu); return logged.size() == 2; }));
  std::lock_guard lk(mu);
  EXPECT_EQ(logged[0], (std::vector<std::string>{"error", "net.on_message_failed", "bad message"}));
  EXPECT_EQ(logged[1][0], "warning");
  EXPECT_EQ(logged[1][1], "net.ws_read_failed");
}

TEST(NetWs, BinaryFrame_ClosesWith1003) {
  Server s(local_config());
  s.websocket("/ws/session/{id}", session_route());
  s.start();
  auto c = WsClient::connect(s.port(), "/ws/session/1?role=viewer");
  ASSERT_TRUE(c.accepted());
  c.send_binary("\x01\x02");
  EXPECT_EQ(c.receive(), std::nullopt);
  EXPECT_EQ(c.close_code(), 1003);
}

// A server whose send queue holds queue_size frames, and a viewer of session 1 whose receive
// buffer is pinned at 32 KB, so that it falls behind as soon as it stops reading.
struct SlowViewer {
  explicit SlowViewer(int queue_size) : server(make_server(queue_size)), client(connect(*server)) {}
  static std::unique_ptr<Server> make_server(int queue_size) {
    auto cfg = local_config();
    cfg.limits.ws_send_queue = queue_size;
    auto s = std::make_unique<Server>(cfg);
    s->websocket("/ws/session/{id}", session_route());
    s->start();
    return s;
  }
  static WsClient connect(Server& s) {
    WsOptions o;
    o.receive_buffer_bytes = 32 * 1024;
    return WsClient::connect(s.port(), "/ws/session/1?role=viewer", o);
  }
  std::unique_ptr<Server> server;
  WsClient client;
};

// A client that does not read while 10 000 droppable frames of 2 KB (20 MB, far more than the
// socket buffers hold: the client's receive buffer is pinned at 32 KB, the server's send buffer
// autotunes to at most a few MB) are published: the queue stays bounded, frames are dropped
// and counted, and when the client reads, the reliable frames published last arrive in order.
// Exact accounting (delivered + dropped = published) makes the test independent of timing.
TEST(NetWs, SlowClient_DropsOldestDroppableAndKeepsReliableInOrder) {
  SlowViewer v(64);
  Server& s = *v.server;
  WsClient& c = v.client;
  ASSERT_TRUE(c.accepted());
  ASSERT_TRUE(wait_for([&] { return s.channel_size("session/1") == 1; }));
  const int n = 10000;
  const std::string pad(2048, '.');
  // In bursts, so that the writer meets the full socket buffers of a client that does not read.
  for (int i = 0; i < n; ++i) {
    s.publish("session/1", frame("d", i, pad), Priority::droppable);
    if (i % 1000 == 999) std::this_thread::sleep_for(20ms);
  }
  for (int i = 0; i < 5; ++i) EXPECT_EQ(s.publish("session/1", frame("r", i), Priority::reliable), 1);
  auto st = s.stats();
  EXPECT_LE(st.ws_queue_peak, 64);
  EXPECT_GT(st.ws_messages_dropped, n / 2);  // at most ~4 MB fit in the socket buffers
  EXPECT_EQ(st.ws_slow_closed, 0);

  int delivered = 0, last = -1;
  std::vector<std::string> reliable;
  while (reliable.size() < 5) {
    auto m = c.receive(10.0);
    ASSERT_TRUE(m) << "connection lost after " << delivered << " droppable and " << reliable.size() << " reliable";
    if ((*m)[0] == 'd') {
      ASSERT_TRUE(reliable.empty()) << "a droppable frame arrived after a reliable one";
      int idx = std::stoi(m->substr(1));
      EXPECT_GT(idx, last);
      last = idx;
      ++delivered;
    } else {
      reliable.push_back(*m);
    }
  }
  EXPECT_EQ(reliable, (std::vector<std::string>{"r0", "r1", "r2", "r3", "r4"}));
  EXPECT_EQ(delivered + s.stats().ws_messages_dropped, n);
  EXPECT_EQ(last, n - 1);  // the newest droppable survives: the oldest ones made room
  EXPECT_FALSE(c.closed());
  std::cout << "[ info ] delivered " << delivered << " droppable, dropped " << s.stats().ws_messages_dropped
            << ", queue peak " << s.stats().ws_queue_peak << "\n";
}

// When the queue is full of reliable frames, the client is closed (1008) and counted.
TEST(NetWs, SlowClientOnReliableFrames_IsClosed) {
  SlowViewer v(16);
  Server& s = *v.server;
  WsClient& c = v.client;
  ASSERT_TRUE(c.accepted());
  ASSERT_TRUE(wait_for([&] { return s.channel_size("session/1") == 1; }));
  const std::string pad(2048, '.');
  int queued = 0;
  for (int i = 0; i < 10000; ++i) queued += s.publish("session/1", frame("r", i, pad), Priority::reliable);
  EXPECT_LT(queued, 10000);
  EXPECT_EQ(s.stats().ws_slow_closed, 1);
  EXPECT_EQ(s.stats().ws_messages_dropped, 0);
  EXPECT_TRUE(wait_for([&] { return s.channel_size("session/1") == 0; }, 5000ms));
}

TEST(NetWs, OnMessage_RunsInOrderPerConnection) {
  auto cfg = local_config();
  cfg.n_worker_threads = 4;
  Server s(cfg);
  std::mutex mu;
  std::map<std::uint64_t, std::vector<int>> got;
  s.websocket("/ws/session/{id}", session_route([&](const std::shared_ptr<WsConnection>& c, const std::string& t) {
    int v = std::stoi(t);
    if (v % 7 == 0) std::this_thread::sleep_for(1ms);  // would let a parallel successor overtake
    std::lock_guard lk(mu);
    got[c->id()].push_back(v);
  }));
  s.start();
  auto c1 = WsClient::connect(s.port(), "/ws/session/1?role=a");
  auto c2 = WsClient::connect(s.port(), "/ws/session/1?role=b");
  for (int i = 0; i < 200; ++i) {
    c1.send(std::to_string(i));
    c2.send(std::to_string(i));
  }
  ASSERT_TRUE(wait_for([&] {
    std::lock_guard lk(mu);
    return got.size() == 2 && got.begin()->second.size() == 200 && got.rbegin()->second.size() == 200;
  }, 5000ms));
  std::vector<int> want(200);
  for (int i = 0; i < 200; ++i) want[i] = i;
  for (auto& [id, v] : got) EXPECT_EQ(v, want) << "connection " << id;
}

TEST(NetWs, Stop_WithClientsConnected_ReturnsPromptly) {
  auto s = std::make_unique<Server>(local_config());
  std::atomic<int> closes{0};
  auto route = session_route();
  route.on_close = [&](const std::shared_ptr<WsConnection>&) { ++closes; };
  s->websocket("/ws/session/{id}", route);
  s->start();
  std::vector<WsClient> clients;
  for (int i = 0; i < 3; ++i) clients.push_back(WsClient::connect(s->port(), "/ws/session/1?role=viewer"));
  ASSERT_TRUE(wait_for([&] { return s->channel_size("session/1") == 3; }));
  auto t0 = std::chrono::steady_clock::now();
  s->stop();
  auto elapsed = std::chrono::steady_clock::now() - t0;
  EXPECT_LT(elapsed, 2s);
  s->stop();  // twice is fine
  for (auto& c : clients) {
    EXPECT_EQ(c.receive(1.0), std::nullopt);
    EXPECT_TRUE(c.closed());
    EXPECT_EQ(c.close_code(), 1001);
  }
  EXPECT_EQ(closes, 3);
  s.reset();
}

// Idle connections are pinged: a client that reads (and so answers pings) stays, one that
// stops reading is closed after the idle timeout.
TEST(NetWs, IdleTimeout_PingsReadersAndClosesTheSilent) {
  auto cfg = local_config();
  cfg.limits.ws_idle_timeout_s = 0.4;
  Server s(cfg);
  s.websocket("/ws/session/{id}", session_route());
  s.start();
  auto reader = WsClient::connect(s.port(), "/ws/session/1?role=a");
  auto silent = WsClient::connect(s.port(), "/ws/session/1?role=b");
  ASSERT_TRUE(wait_for([&] { return s.channel_size("session/1") == 2; }));
  EXPECT_EQ(reader.receive(1.5), std::nullopt);  // 1.5 s of pings answered while reading
  EXPECT_FALSE(reader.closed());
  EXPECT_EQ(s.channel_size("session/1"), 1);      // the silent one is gone
  EXPECT_EQ(s.publish("session/1", "still here", Priority::reliable), 1);
  EXPECT_EQ(reader.receive(), "still here");
  EXPECT_EQ(silent.receive(1.0), std::nullopt);
  EXPECT_TRUE(silent.closed());
}

TEST(NetWs, InboundFlood_IsHandledCompletelyAndInOrder) {
  Server s(local_config());
  std::mutex mu;
  std::vector<int> got;
  s.websocket("/ws/session/{id}", session_route([&](const std::shared_ptr<WsConnection>&, const std::string& t) {
    std::this_thread::sleep_for(std::chrono::microseconds(200));  // slower than the client
    std::lock_guard lk(mu);
    got.push_back(std::stoi(t));
  }));
  s.start();
  auto c = WsClient::connect(s.port(), "/ws/session/1?role=a");
  for (int i = 0; i < 2000; ++i) c.send(std::to_string(i));
  ASSERT_TRUE(wait_for([&] { std::lock_guard lk(mu); return got.size() == 2000; }, 10000ms));
  for (int i = 0; i < 2000; ++i) ASSERT_EQ(got[i], i);
}

// The application may keep a connection past stop() and the Server's end: using and then
// releasing it is harmless.
TEST(NetWs, ConnectionHeldPastTheServer_IsSafeToUseAndRelease) {
  std::shared_ptr<WsConnection> held;
  std::mutex mu;
  {
    Server s(local_config());
    auto route = session_route();
    route.on_open = [&](const std::shared_ptr<WsConnection>& c) {
      std::lock_guard lk(mu);
      held = c;
    };
    s.websocket("/ws/session/{id}", route);
    s.start();
    auto c = WsClient::connect(s.port(), "/ws/session/1?role=a");
    ASSERT_TRUE(wait_for([&] { std::lock_guard lk(mu); return held != nullptr; }));
    s.publish("session/1", "x", Priority::reliable);
  }
  std::lock_guard lk(mu);
  held->send("after", Priority::reliable);
  held->close(1000, "bye");
  EXPECT_EQ(held->channel(), "session/1");
  held.reset();
}
