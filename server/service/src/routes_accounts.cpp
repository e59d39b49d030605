// The routes of the service itself and its tokens: health, who am I, tokens (admin).
#include "service_impl.hpp"

#include "reach/service/auth.hpp"
#include "reach/service/views.hpp"

namespace reach::service {

using nlohmann::json;
namespace fs = std::filesystem;

void Service::Impl::add_account_routes(const std::string& api) {
  route("GET", api + "/health", Access::none, [](const net::Request&, const Principal&) {
    return json_response(200, {{"status", "ok"}, {"version", REACH_VERSION}});
  });
  route("GET", api + "/me", Access::read, [this](const net::Request&, const Principal& p) {
    return json_response(200, {{"role", p.role}, {"label", p.label}, {"token_id", p.token_id}, {"server_id", ctx.server_id}});
  });

  // Tokens (admin).
  route("POST", api + "/tokens", Access::admin, [this](const net::Request& r, const Principal&) {
    const json body = parse_body(r);
    BodyReader b(body);
    const std::string role = b.choice("role", {"admin", "operator", "supervisor"});
    const std::string label = b.string("label", 1, 100);
    b.finish();
    const auto created = auth->create(role, label);
    json j = token_json(created.record);
    j.erase("revoked_utc");
    j["token"] = created.token;
    log.info("token.created", {{"token_id", created.record.id}, {"role", role}, {"label", label}});
    return created_response(201, j, "/api/v1/tokens");
  });
  route("GET", api + "/tokens", Access::admin, [this](const net::Request& r, const Principal&) {
    return json_response(200, page_json(store->tokens(page_from(r)), token_json));
  }, {"after", "limit"});
  route("DELETE", api + "/tokens/{id}", Access::admin, [this](const net::Request& r, const Principal&) {
    const auto id = path_id(r);
    if (!auth->revoke(id)) throw not_found("token", id);
    log.info("token.revoked", {{"token_id", id}});
    return json_response(204, nullptr);
  });
}

}  // namespace reach::service
