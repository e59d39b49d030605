// Sessions: created (the parts built), listed, controlled.
#include "service_impl.hpp"

#include "reach/service/sessions.hpp"

namespace reach::service {

using nlohmann::json;
namespace fs = std::filesystem;

void Service::Impl::add_session_routes(const std::string& api) {
  // Sessions.
  route("POST", api + "/sessions", Access::write, [this](const net::Request& r, const Principal&) {
    return created_response(201, sessions->create(parse_body(r)), "/api/v1/sessions");
  });
  route("GET", api + "/sessions", Access::read, [this](const net::Request& r, const Principal&) {
    const auto subject = query_id(r, "subject_id");
    std::optional<std::string> state;
    if (auto it = r.query.find("state"); it != r.query.end() && !it->second.empty()) state = it->second;
    // Filtering by state keeps paging over the stored order.
    auto page = store->sessions(subject, page_from(r));
    json items = json::array();
    for (const auto& s : page.items)
      if (!state || s.state == *state) items.push_back(sessions->session_json(s));
    return json_response(200, {{"items", items}, {"next", opt(page.next)}});
  }, {"subject_id", "state", "after", "limit"});
  route("GET", api + "/sessions/{id}", Access::read, [this](const net::Request& r, const Principal&) {
    return json_response(200, sessions->get(path_id(r)));
  });
  route("POST", api + "/sessions/{id}/{action}", Access::write, [this](const net::Request& r, const Principal&) {
    const auto id = path_id(r);
    const std::string action = r.params.at("action");
    if (action != "start" && action != "pause" && action != "resume" && action != "stop")
      throw ApiError(404, "http.not_found", "no route POST " + r.path);
    if (!r.body.empty()) {
      const json body = parse_body(r);
      BodyReader(body).finish();  // no fields
    }
    return json_response(200, sessions->control(id, action));
  });
}

}  // namespace reach::service
