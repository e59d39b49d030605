#include "util.hpp"

#include <cctype>

#include <nlohmann/json.hpp>

#include "reach/net/server.hpp"

namespace reach::net {

std::optional<std::string> Request::header(const std::string& lower_case_name) const {
  for (const auto& [k, v] : headers)
    if (k == lower_case_name) return v;
  return std::nullopt;
}

Response error_response(int status, const std::string& code, const std::string& message,
                        const std::string& field) {
  nlohmann::json err = {{"code", code}, {"message", message}, {"field", nullptr}};
  if (!field.empty()) err["field"] = field;
  Response r;
  r.status = status;
  // A message may quote the client's bytes (a JSON parse error does): never fail on bad UTF-8.
  r.body = nlohmann::json{{"error", err}}.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  return r;
}

namespace detail {
namespace fs = std::filesystem;

static int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

std::optional<std::string> percent_decode(std::string_view s, bool plus_is_space) {
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    char c = s[i];
    if (c == '%') {
      if (i + 2 >= s.size()) return std::nullopt;  // needs two hex digits after '%'
      int hi = hex_value(s[i + 1]), lo = hex_value(s[i + 2]);
      if (hi < 0 || lo < 0) return std::nullopt;
      out.push_back(static_cast<char>(hi * 16 + lo));
      i += 2;
    } else if (c == '+' && plus_is_space) {
      out.push_back(' ');
    } else {
      out.push_back(c);
    }
  }
  return out;
}

std::optional<Target> parse_target(std::string_view target) {
  if (target.empty() || target.front() != '/') return std::nullopt;
  Target t;
  auto q = target.find('?');
  std::string_view raw_path = target.substr(0, q);
  if (auto h = raw_path.find('#'); h != std::string_view::npos) raw_path = raw_path.substr(0, h);
  auto p = percent_decode(raw_path, false);
  if (!p) return std::nullopt;
  t.path = *p;
  // Segments are split before decoding so that an encoded "/" stays inside its segment.
  std::size_t start = 1;
  while (start <= raw_path.size()) {
    auto end = raw_path.find('/', start);
    if (end == std::string_view::npos) end = raw_path.size();
    if (end > start) {
      auto seg = percent_decode(raw_path.substr(start, end - start), false);
      if (!seg) return std::nullopt;
      t.segments.push_back(*seg);
    }
    start = end + 1;
  }
  if (q != std::string_view::npos) {
    std::string_view qs = target.substr(q + 1);
    if (auto h = qs.find('#'); h != std::string_view::npos) qs = qs.substr(0, h);
    std::size_t i = 0;
    while (i <= qs.size()) {
      auto amp = qs.find('&', i);
      if (amp == std::string_view::npos) amp = qs.size();
      std::string_view pair = qs.substr(i, amp - i);
      if (!pair.empty()) {
        auto eq = pair.find('=');
        auto k = percent_decode(pair.substr(0, eq), true);
        auto v = percent_decode(eq == std::string_view::npos ? std::string_view{} : pair.substr(eq + 1), true);
        if (!k || !v) return std::nullopt;
        t.query[*k] = *v;  // a repeated key keeps the last
      }
      i = amp + 1;
    }
  }
  return t;
}

std::vector<std::string> split_pattern(const std::string& pattern) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= pattern.size()) {
    auto end = pattern.find('/', start);
    if (end == std::string::npos) end = pattern.size();
    if (end > start) out.push_back(pattern.substr(start, end - start));
    start = end + 1;
  }
  return out;
}

bool match_pattern(const std::vector<std::string>& pattern, const std::vector<std::string>& segments,
                   std::map<std::string, std::string>& params) {
  if (pattern.size() != segments.size()) return false;
  std::map<std::string, std::string> got;
  for (std::size_t i = 0; i < pattern.size(); ++i) {
    const auto& p = pattern[i];
    if (p.size() >= 2 && p.front() == '{' && p.back() == '}') {
      got[p.substr(1, p.size() - 2)] = segments[i];
    } else if (p != segments[i]) {
      return false;
    }
  }
  params = std::move(got);
  return true;
}

bool under_prefix(const StaticMount& m, const std::string& path) {
  if (m.prefix.empty()) return !path.empty() && path.front() == '/';
  if (path.compare(0, m.prefix.size(), m.prefix) != 0) return false;
  return path.size() == m.prefix.size() || path[m.prefix.size()] == '/';
}

// True when p is root or lies below it (both canonical).
static bool inside(const fs::path& root, const fs::path& p) {
  auto r = root.begin(), q = p.begin();
  for (; r != root.end(); ++r, ++q) {
    if (q == p.end() || *r != *q) return false;
  }
  return true;
}

std::optional<StaticHit> resolve_static(const StaticMount& m, const std::string& path) {
  if (!under_prefix(m, path)) return std::nullopt;
  std::string rest = path.substr(m.prefix.size());
  if (rest.find('\0') != std::string::npos || rest.find('\\') != std::string::npos) return std::nullopt;
  // Build the relative path segment by segment: no "..", no ".", no absolute component.
  fs::path rel;
  std::string last;
  std::size_t start = 0;
  while (start <= rest.size()) {
    auto end = rest.find('/', start);
    if (end == std::string::npos) end = rest.size();
    std::string seg = rest.substr(start, end - start);
    if (seg == ".." || seg == ".") return std::nullopt;
    if (!seg.empty()) {
      rel /= seg;
      last = seg;
    }
    start = end + 1;
  }
  std::error_code ec;
  auto candidate = [&](const fs::path& p) -> std::optional<fs::path> {
    fs::path c = fs::weakly_canonical(p, ec);
    if (ec || !inside(m.root, c)) return std::nullopt;
    return c;
  };
  auto c = candidate(m.root / rel);
  if (!c) return std::nullopt;
  if (fs::is_directory(*c, ec)) {
    auto idx = candidate(*c / "index.html");
    if (idx && fs::is_regular_file(*idx, ec)) return StaticHit{*idx, true};
    return std::nullopt;
  }
  if (fs::is_regular_file(*c, ec)) return StaticHit{*c, c->filename() == "index.html"};
  // Client-side routes (no extension) get the fallback; a missing asset stays a 404.
  if (fs::exists(*c, ec) || m.fallback.empty() || last.find('.') != std::string::npos) return std::nullopt;
  auto fb = candidate(m.root / m.fallback);
  if (fb && fs::is_regular_file(*fb, ec)) return StaticHit{*fb, true};
  return std::nullopt;
}

std::string content_type_for(const fs::path& file) {
  static const std::map<std::string, std::string> types = {
      {".html", "text/html; charset=utf-8"},
      {".js", "text/javascript; charset=utf-8"},
      {".mjs", "text/javascript; charset=utf-8"},
      {".css", "text/css; charset=utf-8"},
      {".json", "application/json"},
      {".svg", "image/svg+xml"},
      {".png", "image/png"},
      {".ico", "image/x-icon"},
      {".wasm", "application/wasm"},
      {".map", "application/json"},
      {".txt", "text/plain; charset=utf-8"},
  };
  std::string ext = file.extension().string();
  for (auto& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  auto it = types.find(ext);
  return it == types.end() ? "application/octet-stream" : it->second;
}

}  // namespace detail
}  // namespace reach::net
