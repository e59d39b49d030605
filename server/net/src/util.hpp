#pragma once
// Beast-free helpers of the server: target parsing, route patterns, static file resolution.
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace reach::net::detail {

// Percent-decodes s; '+' becomes a space when plus_is_space (query strings). nullopt on a
// malformed escape ("%4", "%zz").
std::optional<std::string> percent_decode(std::string_view s, bool plus_is_space);

struct Target {
  std::vector<std::string> segments;  // decoded path segments (empty ones dropped)
  std::string path;                   // the whole decoded path
  std::map<std::string, std::string> query;
};
// nullopt when the target is not origin-form ("/...") or has a bad escape.
std::optional<Target> parse_target(std::string_view target);

// "/api/{id}/x" → {"api", "{id}", "x"}.
std::vector<std::string> split_pattern(const std::string& pattern);
// True when segments match the pattern; fills params.
bool match_pattern(const std::vector<std::string>& pattern, const std::vector<std::string>& segments,
                   std::map<std::string, std::string>& params);

struct StaticMount {
  std::string prefix;           // without trailing slash; "" for the root
  std::filesystem::path root;   // canonical
  std::string fallback;
  std::vector<std::string> exclude;  // path prefixes this mount never serves (the API's)
};
// True when the decoded path lies under the mount's prefix.
bool under_prefix(const StaticMount& m, const std::string& path);
struct StaticHit {
  std::filesystem::path file;
  bool is_index = false;  // index.html or the fallback: served with Cache-Control: no-cache
};
// The file to serve, or nullopt (404) for anything missing or outside the root.
std::optional<StaticHit> resolve_static(const StaticMount& m, const std::string& path);
std::string content_type_for(const std::filesystem::path& file);

}  // namespace reach::net::detail
