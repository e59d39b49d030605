// Beast-free pieces of reach::net: target decoding, route patterns, static path resolution.
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "reach/net/server.hpp"
#include "util.hpp"

namespace fs = std::filesystem;
using namespace reach::net;
using namespace reach::net::detail;

TEST(NetUtil, PercentDecode_DecodesEscapesAndRejectsBadOnes) {
  EXPECT_EQ(percent_decode("a%20b%2Fc", false), "a b/c");
  EXPECT_EQ(percent_decode("a+b", true), "a b");
  EXPECT_EQ(percent_decode("a+b", false), "a+b");
  EXPECT_FALSE(percent_decode("%zz", false));
  EXPECT_FALSE(percent_decode("abc%4", false));
  EXPECT_FALSE(percent_decode("%", false));
}

TEST(NetUtil, ParseTarget_SplitsPathAndDecodesQuery) {
  auto t = parse_target("/api/v1/subjects/a%2Fb?name=J%C3%BCrg+x&k=1&k=2&flag");
  ASSERT_TRUE(t);
  EXPECT_EQ(t->path, "/api/v1/subjects/a/b");
  ASSERT_EQ(t->segments.size(), 4u);
  EXPECT_EQ(t->segments[3], "a/b");  // an encoded slash stays inside its segment
  EXPECT_EQ(t->query.at("name"), "J\xC3\xBCrg x");
  EXPECT_EQ(t->query.at("k"), "2");  // a repeated key keeps the last
  EXPECT_EQ(t->query.at("flag"), "");
  EXPECT_FALSE(parse_target("http://host/x"));
  EXPECT_FALSE(parse_target("/a%zz"));
}

TEST(NetUtil, MatchPattern_FillsParamsOnlyOnFullMatch) {
  auto p = split_pattern("/api/v1/subjects/{id}/models");
  std::map<std::string, std::string> params;
  EXPECT_TRUE(match_pattern(p, {"api", "v1", "subjects", "12", "models"}, params));
  EXPECT_EQ(params.at("id"), "12");
  EXPECT_FALSE(match_pattern(p, {"api", "v1", "subjects", "12"}, params));
  EXPECT_FALSE(match_pattern(p, {"api", "v1", "trials", "12", "models"}, params));
  EXPECT_TRUE(match_pattern(split_pattern("/"), {}, params));
}

TEST(NetUtil, ErrorResponse_HasTheProductShape) {
  auto r = error_response(404, "http.not_found", "no such thing");
  EXPECT_EQ(r.status, 404);
  auto j = nlohmann::json::parse(r.body);
  EXPECT_EQ(j["error"]["code"], "http.not_found");
  EXPECT_EQ(j["error"]["message"], "no such thing");
  EXPECT_TRUE(j["error"]["field"].is_null());
  EXPECT_EQ(nlohmann::json::parse(error_response(400, "c", "m", "f").body)["error"]["field"], "f");
}

class NetStaticResolve : public ::testing::Test {
protected:
  void SetUp() override {
    base = fs::temp_directory_path() / ("reach_net_util_" + std::to_string(::getpid()));
    fs::remove_all(base);
    fs::create_directories(base / "www" / "sub");
    std::ofstream(base / "www" / "index.html") << "index";
    std::ofstream(base / "www" / "app.js") << "js";
    std::ofstream(base / "www" / "sub" / "index.html") << "sub";
    std::ofstream(base / "secret.txt") << "secret";
    fs::create_symlink(base / "secret.txt", base / "www" / "leak.txt");
    fs::create_directory_symlink(base, base / "www" / "up");
    m = StaticMount{"", fs::canonical(base / "www"), "index.html"};
  }
  void TearDown() override { fs::remove_all(base); }
  fs::path base;
  StaticMount m;
};

TEST_F(NetStaticResolve, ServesFilesIndexesAndFallback) {
  auto hit = resolve_static(m, "/app.js");
  ASSERT_TRUE(hit);
  EXPECT_EQ(hit->file.filename(), "app.js");
  EXPECT_FALSE(hit->is_index);
  hit = resolve_static(m, "/sub/");
  ASSERT_TRUE(hit);
  EXPECT_EQ(hit->file, m.root / "sub" / "index.html");
  EXPECT_TRUE(hit->is_index);
  hit = resolve_static(m, "/sessions/12/live");  // a client-side route
  ASSERT_TRUE(hit);
  EXPECT_EQ(hit->file, m.root / "index.html");
  EXPECT_FALSE(resolve_static(m, "/missing.js"));  // an asset stays a 404
}

TEST_F(NetStaticResolve, RefusesEverythingOutsideRoot) {
  EXPECT_FALSE(resolve_static(m, "/../secret.txt"));
  EXPECT_FALSE(resolve_static(m, "/sub/../../secret.txt"));
  EXPECT_FALSE(resolve_static(m, "/..\\secret.txt"));
  EXPECT_FALSE(resolve_static(m, std::string("/app.js\0x", 9)));
  EXPECT_FALSE(resolve_static(m, "//" + (base / "secret.txt").string()));
  EXPECT_FALSE(resolve_static(m, "/leak.txt"));        // a symlink out of root
  EXPECT_FALSE(resolve_static(m, "/up/secret.txt"));   // through a symlinked directory
  EXPECT_FALSE(resolve_static(m, "/up/"));
}

TEST_F(NetStaticResolve, PrefixLimitsTheMount) {
  StaticMount p{"/static", m.root, ""};
  EXPECT_TRUE(under_prefix(p, "/static"));
  EXPECT_TRUE(under_prefix(p, "/static/app.js"));
  EXPECT_FALSE(under_prefix(p, "/staticx/app.js"));
  ASSERT_TRUE(resolve_static(p, "/static/app.js"));
  EXPECT_FALSE(resolve_static(p, "/static/nothing"));  // no fallback configured
}

TEST(NetUtil, ContentTypes_CoverTheWebAppsFiles) {
  EXPECT_EQ(content_type_for("a.html"), "text/html; charset=utf-8");
  EXPECT_EQ(content_type_for("a.js"), "text/javascript; charset=utf-8");
  EXPECT_EQ(content_type_for("a.mjs"), "text/javascript; charset=utf-8");
  EXPECT_EQ(content_type_for("a.css"), "text/css; charset=utf-8");
  EXPECT_EQ(content_type_for("a.json"), "application/json");
  EXPECT_EQ(content_type_for("a.svg"), "image/svg+xml");
  EXPECT_EQ(content_type_for("a.PNG"), "image/png");
  EXPECT_EQ(content_type_for("a.ico"), "image/x-icon");
  EXPECT_EQ(content_type_for("a.wasm"), "application/wasm");
  EXPECT_EQ(content_type_for("a.js.map"), "application/json");
  EXPECT_EQ(content_type_for("a.txt"), "text/plain; charset=utf-8");
  EXPECT_EQ(content_type_for("a.bin"), "application/octet-stream");
}
