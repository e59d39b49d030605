#pragma once
// The route table: REST routes, WebSocket routes and static mounts, and the decision of what a
// request is. No Beast here. The table is filled before start() and only read afterwards, so
// the sessions read it from any thread without a lock and keep pointers into it.
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "reach/net/server.hpp"
#include "util.hpp"

namespace reach::net::detail {

struct RouteEntry {
  std::string method;
  std::vector<std::string> pattern;
  Handler handler;
  RouteOptions options;
};

struct WsEntry {
  std::vector<std::string> pattern;
  WsRoute route;
};

// What a request turned out to be.
enum class RouteKind { route, ws, upgrade_required, static_file, not_found, not_allowed, bad };

struct RouteMatch {
  RouteKind kind = RouteKind::not_found;
  const RouteEntry* route = nullptr;         // RouteKind::route
  const WsEntry* ws = nullptr;               // RouteKind::ws, RouteKind::upgrade_required
  const StaticMount* mount = nullptr;        // RouteKind::static_file
  std::string allow;                         // RouteKind::not_allowed: the Allow header
  std::map<std::string, std::string> params; // from the matching pattern
};

class Router {
public:
  void add_route(const std::string& method, const std::string& pattern, Handler handler, RouteOptions options);
  void add_websocket(const std::string& pattern, WsRoute route);
  // Throws reach::Error("net.static_root") when root cannot be resolved.
  void add_static(const std::string& prefix, const std::filesystem::path& root, const std::string& fallback,
                  const std::vector<std::string>& exclude);

  // WebSocket routes first (a plain request to one is 426), then REST routes (a known path
  // with another method is 405), then the static mounts; anything else is 404.
  RouteMatch match(const std::string& method, const Target& target, bool is_upgrade) const;

private:
  std::vector<RouteEntry> routes_;
  std::vector<WsEntry> ws_routes_;
  std::vector<StaticMount> mounts_;
};

}  // namespace reach::net::detail
