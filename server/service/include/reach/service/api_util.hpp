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

#include "reach/core/errors.hpp"
#include "reach/db/store.hpp"
#include "reach/net/server.hpp"

namespace reach::service {

// A reach::Error with its HTTP status and the field it is about; thrown by handlers.
class ApiError : public Error {
public:
  ApiError(int status, std::string code, const std::string& message, std::string field = "")
      : Error(std::move(code), message), status_(status), field_(std::move(field)) {}
  int status() const { return status_; }
  const std::string& field() const { return field_; }
  // More members of the wire error object beside code, message and field (e.g. "owner").
  ApiError& with(const std::string& key, nlohmann::json value) {
    details_[key] = std::move(value);
    return *this;
  }
  const nlohmann::json& details() const { return details_; }

private:
  int status_;
  std::string field_;
  nlohmann::json details_ = nlohmann::json::object();
};

// The one mapping of every error to what goes on the wire, for REST error bodies and WebSocket
// error messages alike: an ApiError as it says; an InvalidArgument 400 request.invalid_field
// naming its parameter; a database constraint 409 request.conflict; a database that cannot be
// written now 503 server.unavailable (retry after 5 s); any other database error, or anything
// unexpected, 500 server.internal without its detail (log it: `internal` says when to).
struct WireError {
  int status = 500;
  std::string code, message, field;
  std::optional<int> retry_after_s;
  nlohmann::json details = nlohmann::json::object();  // an ApiError's further members
  bool internal = false;  // a bug or an unexpected failure: the caller logs e.what()
};
WireError to_wire(const std::exception& e);
net::Response error_response(const WireError& w);       // {"error": {...}} with its status
nlohmann::json error_message(const WireError& w);       // {"type": "error", "code", "message", "field"}
nlohmann::json error_message(const std::string& code, const std::string& message, const std::string& field = "");

// JSON as it goes on the wire: compact, invalid UTF-8 replaced rather than thrown.
std::string wire_text(const nlohmann::json& j);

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
