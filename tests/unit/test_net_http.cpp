// reach::net::Server over real sockets on 127.0.0.1 (ephemeral ports): routing, bodies,
// keep-alive, error mapping, static files.
#include <atomic>
#include <chrono>
#include <fstream>
#include <future>
#include <mutex>
#include <random>
#include <set>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "net_test_client.hpp"
#include "reach/core/errors.hpp"
#include "reach/net/server.hpp"

namespace fs = std::filesystem;
using namespace reach::net;
using reach::net::test::local_config;
using reach::net::test::http;
using reach::net::test::HttpClient;
using json = nlohmann::json;
using namespace std::chrono_literals;

namespace {

Response json_response(const json& j) {
  Response r;
  r.body = j.dump();
  return r;
}

std::string error_code(const std::string& body) {
  auto j = json::parse(body, nullptr, false);
  if (j.is_discarded() || !j.contains("error")) return "<not an error body: " + body.substr(0, 80) + ">";
  return j["error"]["code"];
}

fs::path fresh_dir(const std::string& name) {
  auto d = fs::temp_directory_path() / (name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string random_bytes(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::string s(n, '\0');
  for (auto& c : s) c = static_cast<char>(rng() & 0xFF);
  return s;
}

std::size_t files_in(const fs::path& d) {
  return static_cast<std::size_t>(std::distance(fs::directory_iterator(d), fs::directory_iterator()));
}

}  // namespace

TEST(NetHttp, Route_MatchesParamsAndDecodesQuery) {
  Server s(local_config());
  s.route("GET", "/api/v1/subjects/{id}/models", [](const Request& r) {
    return json_response({{"id", r.params.at("id")}, {"query", r.query}, {"path", r.path}});
  });
  s.start();
  auto res = http(s.port(), "GET", "/api/v1/subjects/s%2012/models?name=a%20b&x=1&x=2&plus=c+d");
  ASSERT_EQ(res.status, 200) << res.error << res.body;
  EXPECT_EQ(res.header("content-type"), "application/json");
  auto j = json::parse(res.body);
  EXPECT_EQ(j["id"], "s 12");
  EXPECT_EQ(j["path"], "/api/v1/subjects/s 12/models");
  EXPECT_EQ(j["query"]["name"], "a b");
  EXPECT_EQ(j["query"]["x"], "2");
  EXPECT_EQ(j["query"]["plus"], "c d");
}

TEST(NetHttp, UnknownPath_Is404AndOtherMethod_Is405WithAllow) {
  Server s(local_config());
  s.route("GET", "/api/v1/subjects", [](const Request&) { return json_response(json::array()); });
  s.route("POST", "/api/v1/subjects", [](const Request&) { return json_response({{"id", 1}}); });
  s.start();
  auto nf = http(s.port(), "GET", "/api/v1/nothing");
  EXPECT_EQ(nf.status, 404);
  EXPECT_EQ(error_code(nf.body), "http.not_found");
  auto na = http(s.port(), "DELETE", "/api/v1/subjects");
  EXPECT_EQ(na.status, 405);
  EXPECT_EQ(error_code(na.body), "http.method_not_allowed");
  EXPECT_EQ(na.header("allow"), "GET, POST");
  EXPECT_EQ(http(s.port(), "POST", "/api/v1/subjects", "{}").status, 200);
  auto st = s.stats();
  EXPECT_EQ(st.requests_total, 3);
  EXPECT_EQ(st.responses_by_status[404], 1);
  EXPECT_EQ(st.responses_by_status[405], 1);
  EXPECT_EQ(st.responses_by_status[200], 1);
}

TEST(NetHttp, MalformedRequest_Is400) {
  Server s(local_config());
  s.route("GET", "/a", [](const Request&) { return json_response({}); });
  s.start();
  auto raw = test::raw_exchange(s.port(), "GARBAGE\x01 / HTTP/1.1\r\n\r\n");
  EXPECT_EQ(raw.substr(0, 12), "HTTP/1.1 400") << raw;
  EXPECT_NE(raw.find("http.bad_request"), std::string::npos);
  auto bad_escape = http(s.port(), "GET", "/a%zz");
  EXPECT_EQ(bad_escape.status, 400);
  EXPECT_EQ(error_code(bad_escape.body), "http.bad_request");
}

TEST(NetHttp, ExpectContinue_IsAnsweredBeforeTheBody) {
  Server s(local_config());
  s.route("POST", "/a", [](const Request& r) { return json_response({{"body", r.body}}); });
  s.start();
  auto raw = test::raw_exchange(s.port(),
                                "POST /a HTTP/1.1\r\nHost: x\r\nExpect: 100-continue\r\nContent-Length: 5\r\n"
                                "Connection: close\r\n\r\nhello");
  EXPECT_EQ(raw.rfind("HTTP/1.1 100 Continue\r\n\r\nHTTP/1.1 200 OK", 0), 0u) << raw;
  EXPECT_NE(raw.find("{\"body\":\"hello\"}"), std::string::npos);
}

TEST(NetHttp, OversizedHeader_Is431) {
  auto cfg = local_config();
  cfg.limits.max_header_bytes = 4096;
  Server s(cfg);
  s.route("GET", "/a", [](const Request&) { return json_response({}); });
  s.start();
  EXPECT_EQ(http(s.port(), "GET", "/a", "", {{"X-Small", std::string(1000, 'x')}}).status, 200);
  auto big = http(s.port(), "GET", "/a", "", {{"X-Big", std::string(8000, 'x')}});
  EXPECT_EQ(big.status, 431);
  EXPECT_EQ(error_code(big.body), "http.header_too_large");
}

TEST(NetHttp, Timeouts_CloseIdleAndStalledConnections) {
  auto cfg = local_config();
  cfg.limits.http_idle_timeout_s = 0.3;
  cfg.limits.http_read_timeout_s = 0.3;
  Server s(cfg);
  s.route("POST", "/a", [](const Request&) { return json_response({}); });
  s.start();
  auto timed = [&](const std::string& bytes) {
    auto t0 = std::chrono::steady_clock::now();
    auto got = test::raw_exchange(s.port(), bytes, 5.0);  // returns when the server closes
    return std::make_pair(got, std::chrono::steady_clock::now() - t0);
  };
  auto [idle, idle_t] = timed("");
  EXPECT_EQ(idle, "");
  EXPECT_LT(idle_t, 2s);
  auto [half_header, hh_t] = timed("POST /a HTTP/1.1\r\nHost: x\r\n");
  EXPECT_LT(hh_t, 2s);
  auto [half_body, hb_t] = timed("POST /a HTTP/1.1\r\nHost: x\r\nContent-Length: 100\r\n\r\n0123456789");
  EXPECT_LT(hb_t, 2s);
  EXPECT_EQ(half_body.find("200 OK"), std::string::npos);
}

TEST(NetHttp, SlowHandler_RunsOnWorkerWhileIoThreadServesOthers) {
  auto cfg = local_config();
  cfg.n_io_threads = 1;
  cfg.n_worker_threads = 2;
  Server s(cfg);
  std::atomic<bool> slow_started{false}, slow_done{false};
  s.route("GET", "/slow", [&](const Request&) {
    slow_started = true;
    std::this_thread::sleep_for(300ms);
    slow_done = true;
    return json_response({{"slow", true}});
  });
  s.route("GET", "/fast", [](const Request&) { return json_response({{"fast", true}}); });
  s.start();
  auto slow = std::async(std::launch::async, [&] { return http(s.port(), "GET", "/slow"); });
  while (!slow_started) std::this_thread::sleep_for(1ms);
  auto t0 = std::chrono::steady_clock::now();
  auto fast = http(s.port(), "GET", "/fast");
  auto fast_elapsed = std::chrono::steady_clock::now() - t0;
  EXPECT_EQ(fast.status, 200);
  EXPECT_FALSE(slow_done) << "the fast request waited for the slow handler";
  EXPECT_LT(fast_elapsed, 200ms);
  EXPECT_EQ(slow.get().status, 200);
}

TEST(NetHttp, BodyOverRouteLimit_Is413) {
  Server s(local_config());
  std::atomic<int> calls{0};
  RouteOptions small;
  small.max_body_bytes = 1000;
  s.route("POST", "/small", [&](const Request& r) {
    ++calls;
    return json_response({{"n", r.body.size()}});
  }, small);
  s.start();
  auto ok = http(s.port(), "POST", "/small", std::string(1000, 'a'));
  EXPECT_EQ(ok.status, 200) << ok.body;
  EXPECT_EQ(json::parse(ok.body)["n"], 1000);
  auto big = http(s.port(), "POST", "/small", std::string(5000, 'a'));
  EXPECT_EQ(big.status, 413) << big.error;
  EXPECT_EQ(error_code(big.body), "http.body_too_large");
  // Without a Content-Length the limit is met while reading.
  auto chunked = http(s.port(), "POST", "/small", std::string(3 << 20, 'a'), {{"transfer-encoding", "chunked"}});
  EXPECT_EQ(chunked.status, 413) << chunked.error;
  EXPECT_EQ(calls, 1);
}

TEST(NetHttp, StreamedBodyOverLimit_Is413AndLeavesNoFile) {
  auto dir = fresh_dir("reach_net_upload_limit");
  Server s(local_config());
  RouteOptions opt;
  opt.max_body_bytes = 1 << 20;
  opt.stream_body_to = dir;
  std::atomic<int> calls{0};
  s.route("PUT", "/upload", [&](const Request&) { ++calls; return json_response({}); }, opt);
  s.start();
  auto declared = http(s.port(), "PUT", "/upload", std::string(3 << 20, 'x'));
  EXPECT_EQ(declared.status, 413) << declared.error;
  auto chunked = http(s.port(), "PUT", "/upload", std::string(3 << 20, 'x'), {{"transfer-encoding", "chunked"}});
  EXPECT_EQ(chunked.status, 413) << chunked.error;
  EXPECT_EQ(error_code(chunked.body), "http.body_too_large");
  EXPECT_EQ(calls, 0);
  EXPECT_EQ(files_in(dir), 0u) << "a partial upload was left behind";
  fs::remove_all(dir);
}

TEST(NetHttp, StreamedUpload_LandsByteExactInAFile) {
  auto dir = fresh_dir("reach_net_upload");
  Server s(local_config());
  RouteOptions opt;
  opt.max_body_bytes = 8 << 20;
  opt.stream_body_to = dir;
  s.route("PUT", "/upload", [](const Request& r) {
    return json_response({{"file", r.body_file ? r.body_file->string() : ""},
                          {"bytes", r.body_bytes},
                          {"in_memory", r.body.size()}});
  }, opt);
  s.start();
  const auto payload = random_bytes(5 << 20, 7);
  for (bool chunked : {false, true}) {
    test::Headers h;
    if (chunked) h.emplace_back("transfer-encoding", "chunked");
    auto res = http(s.port(), "PUT", "/upload", payload, h);
    ASSERT_EQ(res.status, 200) << res.error << res.body;
    auto j = json::parse(res.body);
    EXPECT_EQ(j["bytes"], 5 << 20);
    EXPECT_EQ(j["in_memory"], 0);
    fs::path f = j["file"].get<std::string>();
    EXPECT_EQ(f.parent_path(), dir);
    std::ifstream in(f, std::ios::binary);
    std::string got((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_TRUE(got == payload) << "upload differs (" << got.size() << " bytes)";
    fs::remove(f);
  }
  fs::remove_all(dir);
}

TEST(NetHttp, KeepAlive_ServesSeveralRequestsOnOneConnection) {
  Server s(local_config());
  std::set<std::string> remotes;
  std::mutex mu;
  s.route("POST", "/echo/{n}", [&](const Request& r) {
    std::lock_guard lk(mu);
    remotes.insert(r.remote);
    return json_response({{"n", r.params.at("n")}, {"body", r.body}});
  });
  s.start();
  HttpClient c(s.port());
  for (int i = 0; i < 5; ++i) {
    std::string n = std::to_string(i), body = "b";
    body += n;
    auto res = c.request("POST", "/echo/" + n, body);
    ASSERT_EQ(res.status, 200) << res.error;
    EXPECT_EQ(json::parse(res.body)["body"], body);
  }
  EXPECT_EQ(c.connects(), 1);
  EXPECT_EQ(remotes.size(), 1u);
  EXPECT_EQ(remotes.begin()->rfind("127.0.0.1:", 0), 0u);
  // A 404 keeps the connection too.
  EXPECT_EQ(c.request("GET", "/none").status, 404);
  EXPECT_EQ(c.request("POST", "/echo/9", "x").status, 200);
  EXPECT_EQ(c.connects(), 1);
}

TEST(NetHttp, HandlerExceptions_MapToErrorBodies) {
  Server s(local_config());
  s.route("GET", "/invalid", [](const Request&) -> Response {
    throw reach::InvalidArgument("sigma", "-1", "> 0");
  });
  s.route("GET", "/error", [](const Request&) -> Response { throw reach::Error("db.busy", "database is busy"); });
  s.route("GET", "/std", [](const Request&) -> Response { throw std::runtime_error("boom"); });
  s.route("GET", "/handled", [](const Request&) { return error_response(409, "session.running", "already running"); });
  s.start();
  auto inv = http(s.port(), "GET", "/invalid");
  EXPECT_EQ(inv.status, 400);
  auto j = json::parse(inv.body);
  EXPECT_EQ(j["error"]["code"], "core.invalid_argument");
  EXPECT_EQ(j["error"]["field"], "sigma");
  EXPECT_NE(j["error"]["message"].get<std::string>().find("-1"), std::string::npos);
  auto err = http(s.port(), "GET", "/error");
  EXPECT_EQ(err.status, 500);
  EXPECT_EQ(error_code(err.body), "db.busy");
  auto st = http(s.port(), "GET", "/std");
  EXPECT_EQ(st.status, 500);
  EXPECT_EQ(error_code(st.body), "server.internal");
  EXPECT_EQ(st.body.find("boom"), std::string::npos) << "internal details leaked";
  auto h = http(s.port(), "GET", "/handled");
  EXPECT_EQ(h.status, 409);
  EXPECT_EQ(error_code(h.body), "session.running");
}

// The server's own messages go to ServerConfig::log with a level and an event name. A
// reach::Error is the handler's answer, not a failure, and clients that come and go normally
// are not worth a line.
TEST(NetHttp, LogSink_GetsHandlerFailuresOnly) {
  std::mutex mu;
  std::vector<std::vector<std::string>> logged;
  auto cfg = local_config();
  cfg.log = [&](const std::string& level, const std::string& event, const std::string& message) {
    std::lock_guard lk(mu);
    logged.push_back({level, event, message});
  };
  Server s(cfg);
  s.route("GET", "/std", [](const Request&) -> Response { throw std::runtime_error("boom"); });
  s.route("GET", "/error", [](const Request&) -> Response { throw reach::Error("db.busy", "database is busy"); });
  s.route("GET", "/ok", [](const Request&) { return json_response({{"ok", true}}); });
  s.start();
  EXPECT_EQ(http(s.port(), "GET", "/ok").status, 200);
  EXPECT_EQ(http(s.port(), "GET", "/error").status, 500);
  EXPECT_EQ(http(s.port(), "GET", "/std").status, 500);
  EXPECT_EQ(http(s.port(), "GET", "/missing").status, 404);
  s.stop();
  std::lock_guard lk(mu);
  ASSERT_EQ(logged.size(), 1u);
  EXPECT_EQ(logged[0], (std::vector<std::string>{"error", "net.handler_failed", "boom"}));
}

TEST(NetHttp, BindFailure_NamesTheAddress) {
  Server a(local_config());
  a.start();
  auto cfg = local_config();
  cfg.port = a.port();
  Server b(cfg);
  try {
    b.start();
    FAIL() << "the second bind succeeded";
  } catch (const reach::Error& e) {
    EXPECT_EQ(e.code(), "net.bind_failed");
    std::string msg = e.what();
    EXPECT_NE(msg.find("127.0.0.1:" + std::to_string(a.port())), std::string::npos) << msg;
    EXPECT_NE(msg.find("in use"), std::string::npos) << msg;
  }
}

TEST(NetHttp, MaxConnections_ClosesTheExtraOnesAtOnce) {
  auto cfg = local_config();
  cfg.limits.max_connections = 2;
  Server s(cfg);
  s.route("GET", "/a", [](const Request&) { return json_response({}); });
  s.start();
  auto c1 = std::make_unique<HttpClient>(s.port());
  HttpClient c2(s.port());
  ASSERT_EQ(c1->request("GET", "/a").status, 200);
  ASSERT_EQ(c2.request("GET", "/a").status, 200);
  EXPECT_EQ(s.stats().http_connections, 2);
  auto third = http(s.port(), "GET", "/a");
  EXPECT_EQ(third.status, 0) << "a third connection was served";
  c1.reset();  // frees a slot once the server sees the close
  auto deadline = std::chrono::steady_clock::now() + 3s;
  while (s.stats().http_connections > 1 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(5ms);
  EXPECT_EQ(http(s.port(), "GET", "/a").status, 200);
}

TEST(NetHttp, Stop_IsIdempotentAndClosesKeepAliveConnections) {
  Server s(local_config());
  s.route("GET", "/a", [](const Request&) { return json_response({}); });
  s.start();
  HttpClient c(s.port());
  ASSERT_EQ(c.request("GET", "/a").status, 200);
  auto t0 = std::chrono::steady_clock::now();
  s.stop();
  s.stop();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 2s);
  EXPECT_EQ(c.request("GET", "/a").status, 0);
}

// ---------------------------------------------------------------------------------------------
class NetStatic : public ::testing::Test {
protected:
  void SetUp() override {
    base = fresh_dir("reach_net_static");
    www = base / "www";
    fs::create_directories(www / "sub");
    auto put = [](const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; };
    put(www / "index.html", "<html>index</html>");
    put(www / "sub" / "index.html", "<html>sub</html>");
    for (const char* f : {"app.js", "mod.mjs", "style.css", "data.json", "logo.svg", "a.png", "favicon.ico",
                          "m.wasm", "app.js.map", "notes.txt"})
      put(www / f, std::string("content of ") + f);
    put(base / "secret.txt", "TOP SECRET");
    fs::create_symlink(base / "secret.txt", www / "leak.txt");
    fs::create_directory_symlink(base, www / "up");
    server = std::make_unique<Server>(local_config());
    server->route("GET", "/api/v1/health", [](const Request&) { return json_response({{"ok", true}}); });
    server->static_files("/", www);
    server->start();
  }
  void TearDown() override {
    server.reset();
    fs::remove_all(base);
  }
  test::HttpResult get(const std::string& target) { return http(server->port(), "GET", target); }
  fs::path base, www;
  std::unique_ptr<Server> server;
};

TEST_F(NetStatic, ServesFilesWithTheirContentTypes) {
  const std::map<std::string, std::string> want = {
      {"app.js", "text/javascript; charset=utf-8"}, {"mod.mjs", "text/javascript; charset=utf-8"},
      {"style.css", "text/css; charset=utf-8"},     {"data.json", "application/json"},
      {"logo.svg", "image/svg+xml"},                {"a.png", "image/png"},
      {"favicon.ico", "image/x-icon"},              {"m.wasm", "application/wasm"},
      {"app.js.map", "application/json"},           {"notes.txt", "text/plain; charset=utf-8"}};
  for (const auto& [file, type] : want) {
    auto r = get("/" + file);
    EXPECT_EQ(r.status, 200) << file;
    EXPECT_EQ(r.header("content-type"), type) << file;
    EXPECT_EQ(r.body, "content of " + file);
    EXPECT_EQ(r.header("cache-control"), "") << file;
  }
  EXPECT_EQ(get("/api/v1/health").status, 200);  // routes win over the static mount
}

TEST_F(NetStatic, IndexFallbackAndHead) {
  auto root = get("/");
  EXPECT_EQ(root.status, 200);
  EXPECT_EQ(root.body, "<html>index</html>");
  EXPECT_EQ(root.header("content-type"), "text/html; charset=utf-8");
  EXPECT_EQ(root.header("cache-control"), "no-cache");
  EXPECT_EQ(get("/sub/").body, "<html>sub</html>");
  EXPECT_EQ(get("/sub").body, "<html>sub</html>");
  auto route = get("/sessions/12/live");  // client-side routing
  EXPECT_EQ(route.status, 200);
  EXPECT_EQ(route.body, "<html>index</html>");
  EXPECT_EQ(route.header("cache-control"), "no-cache");
  auto missing = get("/missing.js");
  EXPECT_EQ(missing.status, 404);
  EXPECT_EQ(error_code(missing.body), "http.not_found");
  auto head = http(server->port(), "HEAD", "/app.js");
  EXPECT_EQ(head.status, 200);
  EXPECT_EQ(head.header("content-length"), std::to_string(std::string("content of app.js").size()));
  EXPECT_EQ(head.body, "");
  auto post = http(server->port(), "POST", "/app.js", "x");
  EXPECT_EQ(post.status, 405);
  EXPECT_EQ(post.header("allow"), "GET, HEAD");
}

TEST_F(NetStatic, TraversalAttempts_Are404) {
  const std::vector<std::string> attempts = {
      "/../secret.txt",  "/%2e%2e/secret.txt", "/%2E%2E/secret.txt", "/..%2fsecret.txt",
      "/sub/../../secret.txt", "/sub/%2e%2e/%2e%2e/secret.txt", "/..%5csecret.txt", "/%5c..%5csecret.txt",
      "/app.js%00.txt", "/%2f" + (base / "secret.txt").string().substr(1), "//" + (base / "secret.txt").string().substr(1),
      "/leak.txt", "/up/secret.txt", "/up/www/../secret.txt"};
  for (const auto& t : attempts) {
    auto r = get(t);
    EXPECT_EQ(r.status, 404) << t;
    EXPECT_EQ(r.body.find("TOP SECRET"), std::string::npos) << t;
  }
  // Even raw, unnormalised targets never leave the root.
  auto raw = test::raw_exchange(server->port(), "GET /../../secret.txt HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n");
  EXPECT_EQ(raw.find("TOP SECRET"), std::string::npos);
  EXPECT_EQ(raw.substr(0, 12), "HTTP/1.1 404") << raw;
}
