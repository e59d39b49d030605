#pragma once
// The REST edge: the error every handler may throw (status, stable code, field), a reader that
// checks a JSON body field by field (types, ranges, unknown fields), and small JSON helpers.
#include <cstdint>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "reach/db/store.hpp"
#include "reach/net/server.hpp"

namespace reach::service {

// Thrown by handlers; becomes {"error": {"code", "message", "field"}} with status.
class ApiError : public std::runtime_error {
public:
  ApiError(int status, std::string code, const std::string& message, std::string field = "")
      : std::runtime_error(message), status_(status), code_(std::move(code)), field_(std::move(field)) {}
  int status() const { return status_; }
  const std::string& code() const { return code_; }
  const std::string& field() const { return field_; }

private:
  int status_;
  std::string code_, field_;
};

ApiError not_found(const std::string& resource, std::int64_t id);  // 404 <resource>.not_found
ApiError invalid_field(const std::string& field, const std::string& message);  // 400 request.invalid_field

// Parses the body as a JSON object (400 request.malformed_json / request.invalid_field "").
nlohmann::json parse_body(const net::Request& r);

// Reads the fields of one JSON object; path is the prefix for field names ("source.").
class BodyReader {
public:
  BodyReader(const nlohmann::json& object, std::string path = "");
  bool has(const std::string& name) const;
  std::string string(const std::string& name, std::size_t min_len, std::size_t max_len);
  std::optional<std::string> opt_string(const std::string& name, std::size_t min_len, std::size_t max_len);
  std::string choice(const std::string& name, const std::vector<std::string>& options,
                     std::optional<std::string> fallback = std::nullopt);
  std::int64_t integer(const std::string& name, std::int64_t lo, std::int64_t hi);
  std::optional<std::int64_t> opt_integer(const std::string& name, std::int64_t lo, std::int64_t hi);
  double number(const std::string& name, double lo, double hi, std::optional<double> fallback = std::nullopt);
  std::optional<bool> opt_bool(const std::string& name);
  const nlohmann::json& object(const std::string& name);         // required object
  const nlohmann::json* opt_value(const std::string& name);      // any type, marks it read
  // 400 request.unknown_field for any field not read.
  void finish() const;
  std::string field(const std::string& name) const { return path_ + name; }

private:
  const nlohmann::json& get(const std::string& name);
  const nlohmann::json& j_;
  std::string path_;
  std::set<std::string> read_;
};

std::int64_t path_id(const net::Request& r, const std::string& name = "id");  // 404 on a non-number
db::PageRequest page_from(const net::Request& r);                            // ?after & ?limit
std::optional<std::int64_t> query_id(const net::Request& r, const std::string& name);
net::Response json_response(int status, const nlohmann::json& body);
template <class T, class F>
nlohmann::json page_json(const db::Page<T>& page, F&& to_json) {
  nlohmann::json items = nlohmann::json::array();
  for (const auto& x : page.items) items.push_back(to_json(x));
  return {{"items", items}, {"next", page.next ? nlohmann::json(*page.next) : nlohmann::json(nullptr)}};
}

nlohmann::json opt(const std::optional<std::string>& s);
nlohmann::json opt(const std::optional<std::int64_t>& x);
nlohmann::json opt(const std::optional<double>& x);

}  // namespace reach::service
