// Subjects (created, listed, renamed, deleted with their recordings' files) and the amplifiers sessions may open.
#include "service_impl.hpp"

#include <filesystem>

#include "reach/service/devices.hpp"
#include "reach/service/recordings.hpp"
#include "reach/service/calibrations.hpp"
#include "reach/service/sessions.hpp"
#include "reach/service/views.hpp"

namespace reach::service {

using nlohmann::json;
namespace fs = std::filesystem;

void Service::Impl::add_subject_routes(const std::string& api) {
  // Subjects.
  route("POST", api + "/subjects", Access::write, [this](const net::Request& r, const Principal&) {
    const json body = parse_body(r);
    BodyReader b(body);
    const std::string code = b.string("code", 1, 64);
    if (code.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_.-") != std::string::npos)
      throw invalid_field("code", "may hold only letters, digits, '_', '.' and '-'");
    const std::string notes = b.opt_string("notes", 0, 4096).value_or("");
    b.finish();
    try {
      return created_response(201, subject_json(store->insert_subject(code, notes)), "/api/v1/subjects");
    } catch (const db::DbError& e) {
      if (e.code() == "db.constraint") throw ApiError(409, "subject.conflict", "a subject with code '" + code + "' exists", "code");
      throw;
    }
  });
  route("GET", api + "/subjects", Access::read, [this](const net::Request& r, const Principal&) {
    return json_response(200, page_json(store->subjects(page_from(r)), subject_json));
  }, {"after", "limit"});
  route("GET", api + "/subjects/{id}", Access::read, [this](const net::Request& r, const Principal&) {
    return json_response(200, subject_json(require_subject(path_id(r))));
  });
  route("PATCH", api + "/subjects/{id}", Access::write, [this](const net::Request& r, const Principal&) {
    const auto id = path_id(r);
    const json body = parse_body(r);
    BodyReader b(body);
    const auto code = b.opt_string("code", 1, 64);
    if (code && code->find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_.-") != std::string::npos)
      throw invalid_field("code", "may hold only letters, digits, '_', '.' and '-'");
    const auto notes = b.opt_string("notes", 0, 4096);
    b.finish();
    try {
      const auto s = store->update_subject(id, code, notes);
      if (!s) throw not_found("subject", id);
      return json_response(200, subject_json(*s));
    } catch (const db::DbError& e) {
      if (e.code() == "db.constraint") throw ApiError(409, "subject.conflict", "a subject with code '" + code.value_or("") + "' exists", "code");
      throw;
    }
  });
  route("DELETE", api + "/subjects/{id}", Access::write, [this](const net::Request& r, const Principal&) {
    const auto id = path_id(r);
    require_subject(id);
    if (sessions->subject_live(id) || store->subject_has_live_session(id) || calibrations->subject_running(id))
      throw ApiError(409, "subject.has_live_session", "subject " + std::to_string(id) + " has a live session or calibration");
    // Its recordings' files go with it (the rows go with the subject).
    std::vector<fs::path> files;
    db::PageRequest page;
    page.limit = 500;
    for (;;) {
      const auto p = store->recordings(id, page);
      for (const auto& rec : p.items)
        for (const auto& f : recording_files(ctx.var_dir, rec)) files.push_back(f);
      if (!p.next) break;
      page.after_id = *p.next;
    }
    store->delete_subject(id);
    std::error_code ec;
    for (const auto& f : files) fs::remove(f, ec);
    log.info("subject.deleted", {{"subject_id", id}, {"files_removed", files.size()}});
    return json_response(204, nullptr);
  });

  // Amplifiers: the eegdev plugins present, and which the configuration lets sessions open.
  route("GET", api + "/devices", Access::write, [this](const net::Request&, const Principal&) {
    return json_response(200, devices_json(config));
  });
}

}  // namespace reach::service
