// reach serve's configuration, tokens, metrics and request-body checks (no network).
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "reach/core/errors.hpp"
#include "reach/db/store.hpp"
#include "reach/service/api_util.hpp"
#include "reach/service/auth.hpp"
#include "reach/service/config.hpp"
#include "reach/service/metrics.hpp"

namespace fs = std::filesystem;
using namespace reach::service;
using nlohmann::json;

namespace {
fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("reach-svc-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string invalid_param(const std::function<void()>& f) {
  try {
    f();
  } catch (const reach::InvalidArgument& e) {
    return e.param();
  }
  return "(no error)";
}
}  // namespace

TEST(ServeConfig, Defaults_AreTheEmbeddedService) {
  const ServeConfig c = load_config({}, {});
  EXPECT_EQ(c.bind, "127.0.0.1");
  EXPECT_EQ(c.port, 8080);
  EXPECT_EQ(c.db, "var/reach.db");
  EXPECT_EQ(c.var_dir(), "var");
}

TEST(ServeConfig, Db_PostgresqlUrl_FromFlagEnvOrFile_VarDefaultsToVar) {
  const std::string url = "postgresql://reach:s3cret@/reach?host=/run/postgresql";
  EXPECT_EQ(load_config({"--db", url}, {}).db, url);
  EXPECT_EQ(load_config({}, {{"REACH_DB", url}}).db, url);
  const auto dir = temp_dir("pgconf");
  std::ofstream(dir / "reach.conf") << "db = \"" << url << "\"\n";
  const ServeConfig c = load_config({"--config", (dir / "reach.conf").string()}, {});
  EXPECT_EQ(c.db, url);
  EXPECT_EQ(c.var_dir(), "var");  // a URL has no directory to put the files beside
  EXPECT_EQ(load_config({"--db", url, "--var", "/srv/reach"}, {}).var_dir(), "/srv/reach");
  EXPECT_EQ(load_config({"--db", "/data/lab/reach.db"}, {}).var_dir(), "/data/lab");
  fs::remove_all(dir);
}

TEST(ServeConfig, Precedence_FlagOverEnvOverFileOverDefault) {
  const auto dir = temp_dir("conf");
  const auto file = dir / "reach.conf";
  std::ofstream(file) << "# a lab's settings\nport = 9001\nlog_level = \"debug\"  # quoted\nbind = 0.0.0.0\n";
  // File only.
  ServeConfig c = load_config({"--config", file.string()}, {});
  EXPECT_EQ(c.port, 9001);
  EXPECT_EQ(c.log_level, "debug");
  EXPECT_EQ(c.bind, "0.0.0.0");
  // Environment over file.
  c = load_config({"--config", file.string()}, {{"REACH_PORT", "9002"}});
  EXPECT_EQ(c.port, 9002);
  EXPECT_EQ(c.bind, "0.0.0.0");
  // Flag over environment, both spellings of a flag.
  c = load_config({"--config", file.string(), "--port=9003", "--log-level", "error"}, {{"REACH_PORT", "9002"}});
  EXPECT_EQ(c.port, 9003);
  EXPECT_EQ(c.log_level, "error");
  fs::remove_all(dir);
}

TEST(ServeConfig, FileKeys_TakeTheFlagsSpellingAndTheUnderscoreOne) {
  const auto dir = temp_dir("conf-spelling");
  const auto file = dir / "reach.conf";
  std::ofstream(file) << "log-format = text\nmax-upload-mib = 3\nws_idle_timeout_s = 12\n";
  const ServeConfig c = load_config({"--config", file.string()}, {});
  EXPECT_EQ(c.log_format, "text");
  EXPECT_EQ(c.max_upload_mib, 3);
  EXPECT_DOUBLE_EQ(c.ws_idle_timeout_s, 12.0);
  // The help shows the file spelling beside the flag and the variable.
  EXPECT_NE(usage().find("--log-format  (env REACH_LOG_FORMAT, file log-format, default: auto)"), std::string::npos)
      << usage();
  fs::remove_all(dir);
}

TEST(ServeConfig, UnknownKeys_AreErrorsNamingWhere) {
  const auto dir = temp_dir("conf-bad");
  const auto file = dir / "bad.conf";
  std::ofstream(file) << "port = 1\nprot = 2\n";
  EXPECT_EQ(invalid_param([&] { load_config({"--config", file.string()}, {}); }), file.string() + ":2");
  EXPECT_EQ(invalid_param([] { load_config({"--prot", "1"}, {}); }), "--prot");
  // The command line's own mistakes are usage errors; a bad value is an invalid argument.
  EXPECT_THROW(load_config({"--prot", "1"}, {}), reach::UsageError);
  EXPECT_THROW(load_config({"--port"}, {}), reach::UsageError);
  EXPECT_THROW(load_config({"port"}, {}), reach::UsageError);
  try {
    load_config({"--port", "70000"}, {});
  } catch (const reach::Error& e) {
    EXPECT_EQ(e.code(), "core.invalid_argument");
  }
  EXPECT_EQ(invalid_param([] { load_config({}, {{"REACH_PROT", "1"}}); }), "REACH_PROT");
  EXPECT_EQ(invalid_param([] { load_config({"--port", "70000"}, {}); }), "--port");
  EXPECT_EQ(invalid_param([] { load_config({"--port"}, {}); }), "--port");
  EXPECT_EQ(invalid_param([] { load_config({"--log-format", "xml"}, {}); }), "--log-format");
  EXPECT_EQ(invalid_param([] { load_config({"--config", "/nonexistent/reach.conf"}, {}); }), "--config");
  fs::remove_all(dir);
}

TEST(ServeConfig, Help_ListsEveryKeyWithDefaultAndVariable) {
  bool help = false;
  load_config({"--help"}, {}, &help);
  EXPECT_TRUE(help);
  const std::string u = usage();
  for (const auto& k : config_keys()) {
    std::string flag = "--" + k.name;
    std::replace(flag.begin(), flag.end(), '_', '-');
    EXPECT_NE(u.find(flag), std::string::npos) << flag;
    std::string env = "REACH_" + k.name;
    std::transform(env.begin(), env.end(), env.begin(), ::toupper);
    EXPECT_NE(u.find(env), std::string::npos) << env;
  }
  EXPECT_NE(u.find("default: 8080"), std::string::npos);
}

TEST(TokenAuth, CreatedToken_VerifiesAndIsStoredOnlyHashed) {
  const auto dir = temp_dir("auth");
  auto store = reach::db::Store::open(dir / "reach.db");
  TokenAuth auth(*store);
  EXPECT_FALSE(auth.has_admin());
  const auto created = auth.create("operator", "bench 2");
  const auto p = auth.verify(created.token);
  ASSERT_TRUE(p.has_value());
  EXPECT_EQ(p->role, "operator");
  EXPECT_TRUE(p->can_write());
  EXPECT_FALSE(p->is_admin());
  // The secret is not in the store: only salt and hash.
  const auto stored = store->active_tokens();
  ASSERT_EQ(stored.size(), 1u);
  const std::string secret = created.token.substr(created.token.rfind('.') + 1);
  EXPECT_EQ(stored[0].hash_hex.find(secret), std::string::npos);
  EXPECT_EQ(stored[0].hash_hex, sha256_hex(stored[0].salt_hex + secret));
  // Tampered, truncated and foreign tokens fail; a revoked one too.
  std::string tampered = created.token;
  tampered.back() = tampered.back() == 'A' ? 'B' : 'A';
  EXPECT_FALSE(auth.verify(tampered));
  EXPECT_FALSE(auth.verify(created.token.substr(0, created.token.size() - 1)));
  EXPECT_FALSE(auth.verify("rt.999." + secret));
  EXPECT_FALSE(auth.verify(""));
  EXPECT_FALSE(auth.verify("Bearer " + created.token));
  EXPECT_TRUE(auth.revoke(created.record.id));
  EXPECT_FALSE(auth.verify(created.token));
  EXPECT_EQ(invalid_param([&] { auth.create("root", ""); }), "role");
  fs::remove_all(dir);
}

TEST(TokenAuth, Sha256_MatchesTheStandardVector) {
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(base64url(std::string("\xfb\xff", 2)), "-_8");
}

TEST(FailureLimiter, BlocksAfterTheLimitPerAddress) {
  FailureLimiter lim(3);
  for (int i = 0; i < 3; ++i) {
    EXPECT_FALSE(lim.blocked("10.0.0.1"));
    lim.failed("10.0.0.1");
  }
  EXPECT_TRUE(lim.blocked("10.0.0.1"));
  EXPECT_FALSE(lim.blocked("10.0.0.2"));
}

TEST(Metrics, RenderIsPrometheusTextWithCumulativeBuckets) {
  Metrics m;
  auto& c = m.counter("reach_things_total", "Things");
  c += 3;
  auto& h = m.histogram("reach_latency_seconds", "Latency", {0.001, 0.01, 0.1});
  h.observe(0.0005);
  h.observe(0.005);
  h.observe(0.005);
  h.observe(5.0);
  m.gauge_fn("reach_open", "Open things", [] { return 2.0; });
  const std::string text = m.render();
  EXPECT_NE(text.find("# TYPE reach_things_total counter\nreach_things_total 3\n"), std::string::npos) << text;
  EXPECT_NE(text.find("reach_latency_seconds_bucket{le=\"0.001\"} 1\n"), std::string::npos) << text;
  EXPECT_NE(text.find("reach_latency_seconds_bucket{le=\"0.01\"} 3\n"), std::string::npos) << text;
  EXPECT_NE(text.find("reach_latency_seconds_bucket{le=\"0.10000000000000001\"} 3\n"), std::string::npos) << text;
  EXPECT_NE(text.find("reach_latency_seconds_bucket{le=\"+Inf\"} 4\n"), std::string::npos) << text;
  EXPECT_NE(text.find("reach_latency_seconds_count 4\n"), std::string::npos) << text;
  EXPECT_NE(text.find("reach_open 2\n"), std::string::npos) << text;
  // Median inside the (0.001, 0.01] bucket.
  const double p50 = h.quantile(0.5);
  EXPECT_GT(p50, 0.001);
  EXPECT_LE(p50, 0.01);
}

TEST(BodyReader, NamesTheFieldOfEveryProblem) {
  auto code_field = [](const std::function<void()>& f) {
    try {
      f();
    } catch (const ApiError& e) {
      return e.code() + " " + e.field();
    }
    return std::string("(no error)");
  };
  const json body = {{"code", "S01"}, {"n", 5}, {"source", {{"kind", "virtual"}, {"extra", 1}}}, {"typo", true}};
  EXPECT_EQ(code_field([&] {
              BodyReader b(body);
              b.string("code", 1, 64);
              b.integer("n", 0, 10);
              b.object("source");
              b.finish();
            }),
            "request.unknown_field typo");
  EXPECT_EQ(code_field([&] {
              BodyReader b(body["source"], "source.");
              b.choice("kind", {"virtual", "stream"});
              b.finish();
            }),
            "request.unknown_field source.extra");
  EXPECT_EQ(code_field([&] { BodyReader(body).integer("n", 6, 10); }), "request.invalid_field n");
  EXPECT_EQ(code_field([&] { BodyReader(body).integer("code", 0, 10); }), "request.invalid_field code");
  EXPECT_EQ(code_field([&] { BodyReader(body).string("missing", 1, 2); }), "request.missing_field missing");
  EXPECT_EQ(code_field([&] { BodyReader(body).choice("code", {"A", "B"}); }), "request.invalid_field code");
  reach::net::Request r;
  r.body = "{}";
  EXPECT_EQ(code_field([&] { parse_body(r); }), "http.unsupported_media_type ");  // no Content-Type
  r.headers = {{"content-type", "application/json; charset=utf-8"}};
  EXPECT_NO_THROW(parse_body(r));
  r.body = std::string(100, '[') + std::string(100, ']');
  EXPECT_EQ(code_field([&] { parse_body(r); }), "request.malformed_json ");
  r.body = "{\"a\": \"[[[[[[\"}";  // brackets inside strings do not count as nesting
  EXPECT_NO_THROW(parse_body(r));
  r.body = "[1]";
  EXPECT_EQ(code_field([&] { parse_body(r); }), "request.malformed_json ");
}

// Found by the abuse suite: a JSON parse error quotes the client's bytes, and an error body
// with invalid UTF-8 made dump() throw (500 instead of 400).
TEST(ErrorBody, InvalidUtf8InTheMessage_IsReplacedNotThrown) {
  const auto r = reach::net::error_response(400, "request.malformed_json", std::string("bad \xff\xfe bytes"));
  EXPECT_EQ(r.status, 400);
  const auto j = nlohmann::json::parse(r.body);
  EXPECT_EQ(j["error"]["code"], "request.malformed_json");
  reach::net::Request req;
  req.headers = {{"content-type", "application/json"}};
  req.body = "{\"code\": \"S\xff\"}";
  try {
    parse_body(req);
    FAIL() << "invalid UTF-8 accepted";
  } catch (const ApiError& e) {
    EXPECT_EQ(e.code(), "request.malformed_json");
    EXPECT_NO_THROW(reach::net::error_response(e.status(), e.code(), e.what()));
  }
}

// Found by fuzz_rest_body: a number beyond the range of double makes nlohmann throw
// out_of_range (406), not parse_error; it escaped parse_body and became a 500.
TEST(ParseBody, NumberOverflow_IsMalformedJsonNot500) {
  reach::net::Request req;
  req.headers = {{"content-type", "application/json"}};
  for (const char* body : {"{\"subject_id\": 1e999}", "{\"window_s\": -7777.77e777}",
                           "{\"source\": {\"seed\": 555555555555555555000000000000000000000005e9801558}}"}) {
    req.body = body;
    try {
      parse_body(req);
      FAIL() << "accepted " << body;
    } catch (const ApiError& e) {
      EXPECT_EQ(e.status(), 400) << body;
      EXPECT_EQ(e.code(), "request.malformed_json") << body;
    }
  }
}
