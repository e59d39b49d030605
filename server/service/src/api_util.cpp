#include "reach/service/api_util.hpp"

#include <cmath>
#include <sstream>

namespace reach::service {

WireError to_wire(const std::exception& e) {
  WireError w;
  if (const auto* a = dynamic_cast<const ApiError*>(&e)) {
    w.status = a->status();
    w.code = a->code();
    w.message = a->what();
    w.field = a->field();
    w.details = a->details();
  } else if (const auto* ia = dynamic_cast<const InvalidArgument*>(&e)) {
    w.status = 400;
    w.code = "request.invalid_field";
    w.message = ia->what();
    w.field = ia->param();
  } else if (const auto* d = dynamic_cast<const db::DbError*>(&e)) {
    if (d->code() == "db.constraint") {
      w.status = 409;
      w.code = "request.conflict";
      w.message = d->what();
    } else if (d->code() == "db.unwritable" || d->code() == "db.busy") {
      w.status = 503;
      w.code = "server.unavailable";
      w.message = "the database cannot be written now (" + d->code() + "); try again";
      w.retry_after_s = 5;
    } else {
      w.code = "server.internal";
      w.message = "a database error (" + d->code() + "); the detail is in the server's log";
      w.internal = true;
    }
  } else if (const auto* r = dynamic_cast<const Error*>(&e)) {
    w.code = r->code();
    w.message = r->what();
    w.internal = true;
  } else {
    w.code = "server.internal";
    w.message = e.what();
    w.internal = true;
  }
  return w;
}

namespace {
// The members of a wire error, REST body and WebSocket message alike.
nlohmann::json error_members(const WireError& w) {
  nlohmann::json m = {{"code", w.code}, {"message", w.message},
                      {"field", w.field.empty() ? nlohmann::json(nullptr) : nlohmann::json(w.field)}};
  m.update(w.details);
  return m;
}
}  // namespace

net::Response error_response(const WireError& w) {
  net::Response r;
  r.status = w.status;
  r.body = wire_text({{"error", error_members(w)}});
  if (w.retry_after_s) r.headers.push_back({"Retry-After", std::to_string(*w.retry_after_s)});
  return r;
}

nlohmann::json error_message(const std::string& code, const std::string& message, const std::string& field) {
  WireError w;
  w.code = code;
  w.message = message;
  w.field = field;
  return error_message(w);
}

nlohmann::json error_message(const WireError& w) {
  nlohmann::json m = error_members(w);
  m["type"] = "error";
  return m;
}

std::string wire_text(const nlohmann::json& j) {
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

ApiError not_found(const std::string& resource, std::int64_t id) {
  return ApiError(404, resource + ".not_found", "no " + resource + " with id " + std::to_string(id));
}

ApiError invalid_field(const std::string& field, const std::string& message) {
  return ApiError(400, "request.invalid_field", field + ": " + message, field);
}

nlohmann::json parse_body(const net::Request& r) {
  nlohmann::json j;
  try {
    // Nesting is bounded before parsing, so a hostile body cannot make deep values.
    if (r.body.empty()) throw ApiError(400, "request.malformed_json", "the request needs a JSON body");
    const auto type = r.header("content-type");
    if (!type || type->rfind("application/json", 0) != 0)
      throw ApiError(415, "http.unsupported_media_type", "the body must be sent as Content-Type: application/json");
    for (std::size_t i = 0, level = 0; i < r.body.size(); ++i) {
      const char c = r.body[i];
      if (c == '[' || c == '{') {
        if (++level > 64) throw ApiError(400, "request.malformed_json", "the JSON body is nested deeper than 64 levels");
      } else if (c == ']' || c == '}') {
        if (level > 0) --level;
      } else if (c == '"') {  // skip strings, so brackets inside them do not count
        for (++i; i < r.body.size() && r.body[i] != '"'; ++i)
          if (r.body[i] == '\\') ++i;
      }
    }
    j = nlohmann::json::parse(r.body);
  } catch (const nlohmann::json::exception& e) {
    // parse_error, and out_of_range for a number beyond double ("1e999"; found by fuzz_rest_body)
    throw ApiError(400, "request.malformed_json", std::string("the body is not valid JSON: ") + e.what());
  }
  if (!j.is_object()) throw ApiError(400, "request.malformed_json", "the body must be a JSON object");
  return j;
}

BodyReader::BodyReader(const nlohmann::json& object, std::string path) : j_(object), path_(std::move(path)) {
  if (!j_.is_object()) throw invalid_field(path_.empty() ? "body" : path_.substr(0, path_.size() - 1), "must be an object");
}

bool BodyReader::has(const std::string& name) const { return j_.contains(name) && !j_.at(name).is_null(); }

const nlohmann::json& BodyReader::get(const std::string& name) {
  read_.insert(name);
  if (!j_.contains(name)) throw ApiError(400, "request.missing_field", field(name) + " is required", field(name));
  return j_.at(name);
}

std::string BodyReader::string(const std::string& name, std::size_t min_len, std::size_t max_len) {
  const auto& v = get(name);
  if (!v.is_string()) throw invalid_field(field(name), "must be a string");
  const auto s = v.get<std::string>();
  if (s.size() < min_len || s.size() > max_len)
    throw invalid_field(field(name), "must be " + std::to_string(min_len) + ".." + std::to_string(max_len) + " characters");
  return s;
}

std::optional<std::string> BodyReader::opt_string(const std::string& name, std::size_t min_len, std::size_t max_len) {
  read_.insert(name);
  if (!has(name)) return std::nullopt;
  return string(name, min_len, max_len);
}

std::string BodyReader::choice(const std::string& name, const std::vector<std::string>& options,
                               std::optional<std::string> fallback) {
  read_.insert(name);
  if (!has(name)) {
    if (fallback) return *fallback;
    get(name);  // throws missing_field
  }
  const auto& v = j_.at(name);
  std::string allowed;
  for (const auto& o : options) allowed += (allowed.empty() ? "" : " | ") + o;
  if (!v.is_string()) throw invalid_field(field(name), "must be one of " + allowed);
  const auto s = v.get<std::string>();
  for (const auto& o : options)
    if (s == o) return s;
  throw invalid_field(field(name), "'" + s + "' is not one of " + allowed);
}

std::int64_t BodyReader::integer(const std::string& name, std::int64_t lo, std::int64_t hi) {
  const auto& v = get(name);
  if (!v.is_number_integer()) throw invalid_field(field(name), "must be an integer");
  std::int64_t x = 0;
  if (v.is_number_unsigned()) {
    const auto u = v.get<std::uint64_t>();
    if (u > static_cast<std::uint64_t>(hi)) throw invalid_field(field(name), "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    x = static_cast<std::int64_t>(u);
  } else {
    x = v.get<std::int64_t>();
  }
  if (x < lo || x > hi)
    throw invalid_field(field(name), "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return x;
}

std::optional<std::int64_t> BodyReader::opt_integer(const std::string& name, std::int64_t lo, std::int64_t hi) {
  read_.insert(name);
  if (!has(name)) return std::nullopt;
  return integer(name, lo, hi);
}

double BodyReader::number(const std::string& name, double lo, double hi, std::optional<double> fallback) {
  read_.insert(name);
  if (!has(name)) {
    if (fallback) return *fallback;
    get(name);
  }
  const auto& v = j_.at(name);
  if (!v.is_number()) throw invalid_field(field(name), "must be a number");
  const double x = v.get<double>();
  if (!std::isfinite(x) || x < lo || x > hi) {
    std::ostringstream o;
    o << "must be in [" << lo << ", " << hi << "]";
    throw invalid_field(field(name), o.str());
  }
  return x;
}

std::optional<bool> BodyReader::opt_bool(const std::string& name) {
  read_.insert(name);
  if (!has(name)) return std::nullopt;
  const auto& v = j_.at(name);
  if (!v.is_boolean()) throw invalid_field(field(name), "must be true or false");
  return v.get<bool>();
}

const nlohmann::json& BodyReader::object(const std::string& name) {
  const auto& v = get(name);
  if (!v.is_object()) throw invalid_field(field(name), "must be an object");
  return v;
}

const nlohmann::json* BodyReader::opt_value(const std::string& name) {
  read_.insert(name);
  if (!has(name)) return nullptr;
  return &j_.at(name);
}

void BodyReader::finish() const {
  for (auto it = j_.begin(); it != j_.end(); ++it)
    if (!read_.count(it.key()))
      throw ApiError(400, "request.unknown_field", field(it.key()) + " is not a field of this request", field(it.key()));
}

std::int64_t path_id(const net::Request& r, const std::string& name) {
  const auto it = r.params.find(name);
  const std::string s = it == r.params.end() ? "" : it->second;
  if (s.empty() || s.size() > 18 || s.find_first_not_of("0123456789") != std::string::npos)
    throw ApiError(404, "http.not_found", "'" + s + "' is not an id", name);
  return std::stoll(s);
}

std::optional<std::int64_t> query_id(const net::Request& r, const std::string& name) {
  const auto it = r.query.find(name);
  if (it == r.query.end() || it->second.empty()) return std::nullopt;
  const std::string& s = it->second;
  if (s.size() > 18 || s.find_first_not_of("0123456789") != std::string::npos)
    throw invalid_field(name, "'" + s + "' is not an id");
  return std::stoll(s);
}

db::PageRequest page_from(const net::Request& r) {
  db::PageRequest p;
  if (auto a = query_id(r, "after")) p.after_id = *a;
  if (auto it = r.query.find("limit"); it != r.query.end()) {
    const std::string& s = it->second;
    if (s.empty() || s.size() > 4 || s.find_first_not_of("0123456789") != std::string::npos || std::stoi(s) < 1 ||
        std::stoi(s) > 500)
      throw invalid_field("limit", "'" + s + "' is not an integer in [1, 500]");
    p.limit = std::stoi(s);
  }
  return p;
}

net::Response json_response(int status, const nlohmann::json& body) {
  net::Response r;
  r.status = status;
  r.body = status == 204 ? "" : wire_text(body);
  return r;
}

nlohmann::json opt(const std::optional<std::string>& s) { return s ? nlohmann::json(*s) : nlohmann::json(nullptr); }
nlohmann::json opt(const std::optional<std::int64_t>& x) { return x ? nlohmann::json(*x) : nlohmann::json(nullptr); }
nlohmann::json opt(const std::optional<double>& x) { return x ? nlohmann::json(*x) : nlohmann::json(nullptr); }

}  // namespace reach::service
