#include "router.hpp"

#include <system_error>

#include "reach/core/errors.hpp"

namespace reach::net::detail {
namespace fs = std::filesystem;

void Router::add_route(const std::string& method, const std::string& pattern, Handler handler, RouteOptions options) {
  routes_.push_back(RouteEntry{method, split_pattern(pattern), std::move(handler), std::move(options)});
}

void Router::add_websocket(const std::string& pattern, WsRoute route) {
  ws_routes_.push_back(WsEntry{split_pattern(pattern), std::move(route)});
}

void Router::add_static(const std::string& prefix, const fs::path& root, const std::string& fallback,
                        const std::vector<std::string>& exclude) {
  std::string p = prefix;
  while (!p.empty() && p.back() == '/') p.pop_back();
  std::error_code ec;
  auto canon = fs::weakly_canonical(fs::absolute(root), ec);
  if (ec) throw reach::Error("net.static_root", "cannot resolve static root " + root.string() + ": " + ec.message());
  mounts_.push_back(StaticMount{p, canon, fallback, exclude});
}

RouteMatch Router::match(const std::string& method, const Target& t, bool is_upgrade) const {
  RouteMatch m;
  for (const auto& w : ws_routes_) {
    std::map<std::string, std::string> params;
    if (match_pattern(w.pattern, t.segments, params)) {
      m.ws = &w;
      m.params = std::move(params);
      m.kind = is_upgrade ? RouteKind::ws : RouteKind::upgrade_required;
      return m;
    }
  }
  for (const auto& r : routes_) {
    std::map<std::string, std::string> params;
    if (!match_pattern(r.pattern, t.segments, params)) continue;
    if (r.method == method) {
      m.route = &r;
      m.params = std::move(params);
      m.kind = RouteKind::route;
      return m;
    }
    if (m.allow.find(r.method) == std::string::npos) m.allow += (m.allow.empty() ? "" : ", ") + r.method;
  }
  if (!m.allow.empty()) {
    m.kind = RouteKind::not_allowed;
    return m;
  }
  for (const auto& mount : mounts_) {
    if (!under_prefix(mount, t.path)) continue;
    bool excluded = false;
    for (const auto& x : mount.exclude) excluded = excluded || t.path.rfind(x, 0) == 0;
    if (excluded) continue;
    if (method == "GET" || method == "HEAD") {
      m.mount = &mount;
      m.kind = RouteKind::static_file;
    } else {
      m.allow = "GET, HEAD";
      m.kind = RouteKind::not_allowed;
    }
    return m;
  }
  m.kind = RouteKind::not_found;
  return m;
}

}  // namespace reach::net::detail
