// Calibrations (jobs that make models) and the models: listed, imported, activated.
#include "service_impl.hpp"

#include "reach/calib/model.hpp"
#include "reach/core/online.hpp"
#include "reach/service/calibrations.hpp"
#include "reach/service/views.hpp"

namespace reach::service {

using nlohmann::json;
namespace fs = std::filesystem;

void Service::Impl::add_model_routes(const std::string& api) {
  // Calibrations.
  route("POST", api + "/subjects/{id}/calibrations", Access::write, [this](const net::Request& r, const Principal&) {
    const auto id = path_id(r);
    return created_response(202, calibrations->create(id, parse_body(r)), "/api/v1/calibrations");
  });
  route("GET", api + "/subjects/{id}/calibrations", Access::read, [this](const net::Request& r, const Principal&) {
    const auto id = path_id(r);
    require_subject(id);
    return json_response(200, page_json(store->calibrations(id, page_from(r)), calibration_json));
  }, {"after", "limit"});
  route("GET", api + "/calibrations/{id}", Access::read, [this](const net::Request& r, const Principal&) {
    const auto id = path_id(r);
    const auto c = store->calibration(id);
    if (!c) throw not_found("calibration", id);
    return json_response(200, calibration_json(*c));
  });

  // Models.
  route("GET", api + "/subjects/{id}/models", Access::read, [this](const net::Request& r, const Principal&) {
    const auto id = path_id(r);
    require_subject(id);
    const auto page = page_from(r);
    json items = json::array();
    std::optional<std::int64_t> next;
    for (const auto& m : store->models(id)) {
      if (m.id <= page.after_id) continue;
      if (static_cast<int>(items.size()) == page.limit) {
        next = items.back()["id"].get<std::int64_t>();
        break;
      }
      items.push_back(model_summary_json(m));
    }
    return json_response(200, {{"items", items}, {"next", opt(next)}});
  }, {"after", "limit"});
  // A model trained elsewhere (reach calibrate --model-out, another server): the body is the
  // model file as written. It is parsed the way sessions will load it and its decoder built, so
  // that a model refused later is refused now; ?activate=false keeps the active model.
  route("POST", api + "/subjects/{id}/models", Access::write, [this](const net::Request& r, const Principal&) {
    const auto id = path_id(r);
    require_subject(id);
    bool activate = true;
    if (r.query.count("activate")) {
      const std::string& a = r.query.at("activate");
      if (a != "true" && a != "false") throw invalid_field("activate", "must be true or false, not '" + a + "'");
      activate = a == "true";
    }
    const json body = parse_body(r);
    try {
      const calib::CalibrationModel m = calib::model_from_json(body);
      const core::OnlineDecoder check(m.online_params());
      (void)check;
    } catch (const Error& e) {
      throw ApiError(422, "data.model_format", std::string("the body is not a calibration model this server can use: ") + e.what());
    }
    const db::Model m = store->insert_model(id, std::nullopt, body, activate);
    log.info("model.imported", {{"model_id", m.id}, {"subject_id", id}, {"version", m.version}, {"active", m.active}});
    return created_response(201, model_summary_json(m), "/api/v1/models");
  }, {"activate"});
  route("GET", api + "/models/{id}", Access::read, [this](const net::Request& r, const Principal&) {
    const auto id = path_id(r);
    const auto m = store->model(id);
    if (!m) throw not_found("model", id);
    return json_response(200, model_json(*m));
  });
  route("POST", api + "/subjects/{id}/models/{mid}/activate", Access::write, [this](const net::Request& r, const Principal&) {
    const auto id = path_id(r);
    const auto mid = path_id(r, "mid");
    require_subject(id);
    if (!store->activate_model(id, mid)) throw ApiError(404, "model.not_found", "subject " + std::to_string(id) + " has no model " + std::to_string(mid));
    return json_response(200, model_summary_json(*store->model(mid)));
  });
}

}  // namespace reach::service
