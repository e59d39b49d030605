#include "reach/service/service.hpp"

#include <sys/stat.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <algorithm>
#include <map>
#include <optional>
#include <sstream>

#include "reach/calib/model.hpp"
#include "reach/core/errors.hpp"
#include "reach/core/online.hpp"
#include "reach/db/writer.hpp"
#include "reach/calib/protocol.hpp"
#include "reach/eeg/biosig_reader.hpp"
#include "reach/eeg/biosig_writer.hpp"
#include "reach/eeg/raw_recording.hpp"
#include "reach/net/server.hpp"
#include "reach/service/api_util.hpp"
#include "reach/service/auth.hpp"
#include "reach/service/calibrations.hpp"
#include "reach/service/context.hpp"
#include "reach/service/devices.hpp"
#include "reach/service/recordings.hpp"
#include "reach/service/experiments.hpp"
#include "reach/service/sessions.hpp"
#include "reach/service/stream_input.hpp"
#include "reach/service/views.hpp"

#ifndef REACH_VERSION
#define REACH_VERSION "0.0.0"
#endif
#ifndef REACH_WEB_DIST
#define REACH_WEB_DIST ""
#endif

namespace reach::service {

using nlohmann::json;
namespace fs = std::filesystem;

std::string default_web_root() {
  // The build's web client, else an installed one (<prefix>/share/reach/web beside bin/reach).
  const std::string dist = REACH_WEB_DIST;
  std::error_code ec;
  if (!dist.empty() && fs::exists(fs::path(dist) / "index.html", ec)) return dist;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = exe.parent_path().parent_path() / "share" / "reach" / "web";
    if (fs::exists(installed / "index.html", ec)) return installed.string();
  }
  return "";
}

namespace {

enum class Access { none, read, write, admin, monitor };  // monitor: admin or supervisor

std::optional<std::string> bearer(const net::Request& r) {
  const auto h = r.header("authorization");
  if (!h) return std::nullopt;
  const std::string& v = *h;
  if (v.size() > 7 && (v.rfind("Bearer ", 0) == 0 || v.rfind("bearer ", 0) == 0)) return v.substr(7);
  return std::string();  // present but not a bearer token
}

std::string client_address(const net::Request& r) {
  const auto colon = r.remote.rfind(':');
  return colon == std::string::npos ? r.remote : r.remote.substr(0, colon);
}

// A WebSocket's token (?token= or the subprotocol "bearer.<token>") and whether the client
// offered the "reach.v1" subprotocol.
std::pair<std::string, bool> ws_credentials(const net::Request& r) {
  std::string token;
  bool offered_v1 = false;
  if (auto it = r.query.find("token"); it != r.query.end()) token = it->second;
  if (auto proto = r.header("sec-websocket-protocol")) {
    std::stringstream ss(*proto);
    for (std::string item; std::getline(ss, item, ',');) {
      const auto b = item.find_first_not_of(' ');
      item = b == std::string::npos ? "" : item.substr(b);
      while (!item.empty() && item.back() == ' ') item.pop_back();
      if (item == "reach.v1") offered_v1 = true;
      else if (item.rfind("bearer.", 0) == 0) token = item.substr(7);
    }
  }
  return {token, offered_v1};
}

// A 201/202 answer with the Location of what it made (body["id"] under base).
net::Response created_response(int status, const json& body, const std::string& base) {
  net::Response r = json_response(status, body);
  r.headers.push_back({"Location", base + "/" + std::to_string(body.at("id").get<std::int64_t>())});
  return r;
}

}  // namespace

struct Service::Impl {
  ServeConfig config;
  Logger& log;
  std::unique_ptr<db::Store> store;
  std::unique_ptr<db::StepWriter> writer;
  std::unique_ptr<TokenAuth> auth;
  std::unique_ptr<FailureLimiter> limiter;
  Metrics metrics;
  std::unique_ptr<net::Server> server;
  StreamHub stream;
  ServiceContext ctx;
  std::unique_ptr<SessionManager> sessions;
  std::atomic<SessionManager*> sessions_ptr{nullptr};  // for the writer thread's callback
  std::unique_ptr<CalibrationManager> calibrations;
  std::unique_ptr<ExperimentManager> experiments;
  std::optional<std::string> admin_token;
  std::atomic<std::int64_t>* auth_failures = nullptr;
  bool started = false, stopped = false;

  Impl(ServeConfig c, Logger& l) : config(std::move(c)), log(l) {}

  // --- the REST edge: auth, errors, metrics ---
  net::Handler guarded(Access access, std::function<net::Response(const net::Request&, const Principal&)> h) {
    return [this, access, h = std::move(h)](const net::Request& r) -> net::Response {
      try {
        Principal p;
        if (access != Access::none) {
          // Failed authentications are limited per address: past the limit, a wrong token gets
          // 429 (without a verdict) for a minute; a valid token still passes.
          const std::string who = client_address(r);
          const auto tok = bearer(r);
          if (!tok) {
            ++*auth_failures;
            auto resp = net::error_response(401, "auth.missing_token", "this route needs an Authorization: Bearer token");
            resp.headers.push_back({"WWW-Authenticate", "Bearer"});
            return resp;
          }
          const auto principal = auth->verify(*tok);
          if (!principal) {
            ++*auth_failures;
            if (limiter->blocked(who)) {
              auto resp = net::error_response(429, "auth.rate_limited", "too many failed authentications from " + who + "; wait a minute");
              resp.headers.push_back({"Retry-After", "60"});
              return resp;
            }
            limiter->failed(who);
            auto resp = net::error_response(401, "auth.invalid_token", "the token is not valid (unknown, revoked or malformed)");
            resp.headers.push_back({"WWW-Authenticate", "Bearer error=\"invalid_token\""});
            return resp;
          }
          p = *principal;
          if ((access == Access::write && !p.can_write()) || (access == Access::admin && !p.is_admin()) ||
              (access == Access::monitor && p.role != "admin" && p.role != "supervisor"))
            return net::error_response(403, "auth.forbidden",
                                       "role " + p.role + " may not " + r.method + " " + r.path);
        }
        return h(r, p);
      } catch (const std::exception& e) {
        const WireError w = to_wire(e);
        if (w.internal) log.error("server.internal", {{"path", r.path}, {"code", w.code}, {"error", e.what()}});
        return error_response(w);
      }
    };
  }

  // query: the query parameters the route takes; any other is 400 request.unknown_field.
  // Without options a route takes JSON bodies up to max_body_kib; a route that passes its own
  // (the uploads) keeps the limit it set.
  void route(const std::string& method, const std::string& pattern, Access access,
             std::function<net::Response(const net::Request&, const Principal&)> h,
             std::vector<std::string> query = {}, std::optional<net::RouteOptions> options = std::nullopt) {
    net::RouteOptions opt = options.value_or(net::RouteOptions{});
    if (!options) opt.max_body_bytes = config.max_body_kib * 1024;
    auto checked = [h = std::move(h), query = std::move(query)](const net::Request& r, const Principal& p) {
      for (const auto& [name, value] : r.query)
        if (std::find(query.begin(), query.end(), name) == query.end())
          throw ApiError(400, "request.unknown_field", "'" + name + "' is not a query parameter of " + r.path, name);
      return h(r, p);
    };
    server->route(method, pattern, guarded(access, std::move(checked)), opt);
  }

  db::Subject require_subject(std::int64_t id) {
    auto s = store->subject(id);
    if (!s) throw not_found("subject", id);
    return *s;
  }

  void add_routes();
  void add_websockets();
};

void Service::Impl::add_routes() {
  const std::string api = "/api/v1";
  route("GET", api + "/health", Access::none, [](const net::Request&, const Principal&) {
    return json_response(200, {{"status", "ok"}, {"version", REACH_VERSION}});
  });
  route("GET", api + "/me", Access::read, [](const net::Request&, const Principal& p) {
    return json_response(200, {{"role", p.role}, {"label", p.label}, {"token_id", p.token_id}});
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

  // Recordings.
  net::RouteOptions upload;
  upload.max_body_bytes = config.max_upload_mib * 1024 * 1024;
  upload.stream_body_to = ctx.var_dir / "uploads";
  fs::create_directories(*upload.stream_body_to);
  // Partial uploads and exports are made for one request; a server that died during one left
  // them behind.
  {
    std::error_code ec;
    for (auto it = fs::directory_iterator(ctx.var_dir / "uploads", ec); !ec && it != fs::directory_iterator(); it.increment(ec))
      if (it->path().extension() == ".part") fs::remove(it->path(), ec);
    fs::remove_all(ctx.var_dir / "exports", ec);  // nothing in it outlives its request
  }
  route("POST", api + "/subjects/{id}/recordings", Access::write, [this](const net::Request& r, const Principal&) {
    const auto id = path_id(r);
    struct Cleanup {
      std::optional<fs::path> p;
      ~Cleanup() {
        std::error_code ec;
        if (p) fs::remove(*p, ec);
      }
    } cleanup{r.body_file};
    require_subject(id);
    const auto fmt_it = r.query.find("format");
    const std::string format = fmt_it == r.query.end() ? "" : fmt_it->second;
    if (format != "gdf" && format != "edf" && format != "bdf" && format != "mat")
      throw invalid_field("format", "'" + format + "' is not gdf | edf | bdf | mat");
    const auto type = r.header("content-type");
    if (!type || type->rfind("application/octet-stream", 0) != 0)
      throw ApiError(415, "http.unsupported_media_type", "upload the file as Content-Type: application/octet-stream");
    if (!r.body_file || r.body_bytes == 0) throw ApiError(400, "request.missing_field", "the body must hold the file", "body");
    std::string name = r.query.count("name") ? r.query.at("name") : "upload." + format;
    if (name.size() > 200) name = name.substr(0, 200);
    const auto dir = ctx.var_dir / "recordings";
    fs::create_directories(dir);
    // Hashed in blocks and read by its header alone: memory stays bounded whatever the size.
    db::Recording rec;
    rec.subject_id = id;
    rec.origin = "upload";
    rec.format = format;
    rec.bytes = static_cast<std::int64_t>(fs::file_size(*r.body_file));
    rec.sha256_hex = file_sha256_hex(*r.body_file);
    const std::string stored = "upload-" + rec.sha256_hex.substr(0, 16) + "." + format;
    rec.path = "recordings/" + stored;
    rec.meta = {{"file_name", name}};
    fs::rename(*r.body_file, dir / stored);
    cleanup.p = dir / stored;  // removed again unless the file is readable
    if (format != "mat") {
      try {
        const auto header = eeg::read_biosig_header(dir / stored);
        rec.srate_hz = header.srate_hz;
        rec.n_channels = static_cast<int>(header.channel_names.size());
        rec.n_samples = header.n_samples;
        rec.meta["channel_names"] = header.channel_names;
        rec.meta["n_events"] = header.n_events;
      } catch (const std::exception& e) {
        const auto* de = dynamic_cast<const DataError*>(&e);
        throw ApiError(422, de ? de->code() : "data.parse", std::string("the file is not a readable ") + format + " recording: " + e.what(), "body");
      }
    } else {
      // MATLAB files hold epochs in a layout the uploader knows; the header is checked on use.
      char head[6] = {};
      std::ifstream(dir / stored, std::ios::binary).read(head, sizeof head);
      if (rec.bytes < 128 || std::string(head, sizeof head) != "MATLAB")
        throw ApiError(422, "data.parse", "the file is not a MATLAB .mat file (no MATLAB header)", "body");
    }
    const auto saved = store->insert_recording(rec);
    cleanup.p.reset();
    log.info("recording.uploaded", {{"recording_id", saved.id}, {"subject_id", id}, {"bytes", saved.bytes}});
    return created_response(201, recording_json(saved), "/api/v1/recordings");
  }, {"format", "name"}, upload);
  route("GET", api + "/subjects/{id}/recordings", Access::read, [this](const net::Request& r, const Principal&) {
    const auto id = path_id(r);
    require_subject(id);
    return json_response(200, page_json(store->recordings(id, page_from(r)), recording_json));
  }, {"after", "limit"});
  route("GET", api + "/recordings/{id}", Access::read, [this](const net::Request& r, const Principal&) {
    const auto id = path_id(r);
    const auto rec = store->recording(id);
    if (!rec) throw not_found("recording", id);
    return json_response(200, recording_json(*rec));
  });

  // The samples and markers of a recording as a file any EEG toolbox opens (MNE, EEGLAB,
  // libbiosig): GDF 2, EDF+ or BDF+. An upload asked for in its own format goes out as it came;
  // anything else is written for the request.
  route("GET", api + "/recordings/{id}/data", Access::read, [this](const net::Request& r, const Principal&) {
    const auto id = path_id(r);
    const auto rec = store->recording(id);
    if (!rec) throw not_found("recording", id);
    const std::string format = r.query.count("format") ? r.query.at("format") : "gdf";
    if (format != "gdf" && format != "edf" && format != "bdf")
      throw invalid_field("format", "'" + format + "' is not a format this server writes (gdf | edf | bdf)");
    if (rec->format == "mat")
      throw ApiError(422, "request.impossible", "a .mat recording holds epochs, not a continuous recording to export");
    net::Response resp;
    resp.content_type = "application/octet-stream";
    const std::string name = "recording-" + std::to_string(id) + "." + format;
    resp.headers.push_back({"Content-Disposition", "attachment; filename=\"" + name + "\""});
    const fs::path stored = ctx.var_dir / rec->path;
    if (rec->format == format) {
      resp.body_file = stored;
      return resp;
    }
    const eeg::Recording data = rec->format == "reach-f32" ? eeg::load_raw(stored) : eeg::read_biosig(stored);
    const auto subject = store->subject(rec->subject_id);
    const fs::path dir = ctx.var_dir / "exports";
    fs::create_directories(dir);
    static std::atomic<std::uint64_t> n_exports{0};
    const fs::path out = dir / ("export-" + std::to_string(id) + "-" + std::to_string(n_exports++) + "." + format);
    try {
      eeg::write_eeg_file(data, out, eeg::eeg_file_format_from(format),
                          {subject ? subject->code : "", rec->origin + " recording " + std::to_string(id), "uV"});
    } catch (...) {
      std::error_code ec;
      fs::remove(out, ec);
      throw;
    }
    resp.body_file = out;
    resp.remove_body_file = true;
    return resp;
  }, {"format"});

  // Retention is the operator's: a recording and its files go; the calibrations and sessions
  // that recorded it keep a null link. One a live session or running calibration is writing or
  // reading is refused.
  route("DELETE", api + "/recordings/{id}", Access::admin, [this](const net::Request& r, const Principal&) {
    const auto id = path_id(r);
    const auto rec = store->recording(id);
    if (!rec) throw not_found("recording", id);
    if (sessions->uses_recording(id) || calibrations->uses_recording(id))
      throw ApiError(409, "recording.in_use", "recording " + std::to_string(id) + " is used by a live session or a running calibration");
    store->delete_recording(id);
    std::error_code ec;
    for (const auto& f : recording_files(ctx.var_dir, *rec)) fs::remove(f, ec);
    log.info("recording.deleted", {{"recording_id", id}, {"bytes", rec->bytes}});
    return json_response(204, nullptr);
  });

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

  // Trials and results.
  auto trial_filter = [](const net::Request& r) {
    db::TrialFilter f;
    f.subject_id = query_id(r, "subject_id");
    f.session_id = query_id(r, "session_id");
    auto text = [&](const char* k, std::initializer_list<const char*> allowed) -> std::optional<std::string> {
      const auto it = r.query.find(k);
      if (it == r.query.end() || it->second.empty()) return std::nullopt;
      for (const char* a : allowed)
        if (it->second == a) return it->second;
      std::string list;
      for (const char* a : allowed) list += (list.empty() ? "" : " | ") + std::string(a);
      throw invalid_field(k, "'" + it->second + "' is not " + list);
    };
    f.method = text("method", {"proposed", "dav", "dv"});
    f.task = text("task", {"single", "multi"});
    f.status = text("status", {"running", "hit", "failed", "aborted"});
    return f;
  };
  route("GET", api + "/trials", Access::read, [this, trial_filter](const net::Request& r, const Principal&) {
    return json_response(200, page_json(store->trials(trial_filter(r), page_from(r)), trial_json));
  }, {"subject_id", "session_id", "method", "task", "status", "after", "limit"});
  route("GET", api + "/trials.csv", Access::read, [this, trial_filter](const net::Request& r, const Principal&) {
    // A page of trials (the same paging as GET /trials), every step of each; the next cursor
    // in X-Next-After.
    const auto page = store->trials(trial_filter(r), page_from(r));
    std::string csv = trials_csv_header();
    for (const auto& t : page.items) csv += trial_csv_rows(t, store->steps(t.id));
    net::Response resp;
    resp.content_type = "text/csv; charset=utf-8";
    resp.body = std::move(csv);
    resp.headers.push_back({"Content-Disposition", "attachment; filename=\"trials.csv\""});
    if (page.next) resp.headers.push_back({"X-Next-After", std::to_string(*page.next)});
    return resp;
  }, {"subject_id", "session_id", "method", "task", "status", "after", "limit"});
  route("GET", api + "/trials/{id}", Access::read, [this](const net::Request& r, const Principal&) {
    const auto id = path_id(r);
    const auto t = store->trial(id);
    if (!t) throw not_found("trial", id);
    json j = trial_json(*t);
    json steps = json::array();
    for (const auto& s : store->steps(id)) steps.push_back(step_json(s));
    j["steps"] = steps;
    return json_response(200, j);
  });
  route("GET", api + "/results/summary", Access::read, [this](const net::Request& r, const Principal&) {
    db::TrialFilter f;
    f.subject_id = query_id(r, "subject_id");
    if (f.subject_id) require_subject(*f.subject_id);
    ResultsSummary summary;  // running sums only: memory bounded by one page, whatever the store holds
    db::PageRequest p;
    p.limit = 500;
    for (;;) {
      const auto page = store->trials(f, p);
      for (const auto& t : page.items) summary.add(t);
      if (!page.next) break;
      p.after_id = *page.next;
    }
    return json_response(200, {{"subject_id", opt(f.subject_id)}, {"methods", summary.methods()}});
  }, {"subject_id"});
  // Experiments (issue 8): the paper's study on a virtual cohort, stored like any sessions.
  route("POST", api + "/experiments", Access::write, [this](const net::Request& r, const Principal&) {
    return created_response(202, experiments->create(parse_body(r)), "/api/v1/experiments");
  });
  route("GET", api + "/experiments", Access::read, [this](const net::Request& r, const Principal&) {
    return json_response(200, page_json(store->experiments(page_from(r)), experiment_json));
  }, {"after", "limit"});
  route("GET", api + "/experiments/{id}", Access::read, [this](const net::Request& r, const Principal&) {
    return json_response(200, experiments->get(path_id(r)));
  });
  route("GET", api + "/events", Access::read, [this](const net::Request& r, const Principal&) {
    return json_response(200, page_json(store->events(query_id(r, "session_id"), page_from(r)), event_json));
  }, {"session_id", "after", "limit"});

  // Prometheus.
  route("GET", "/metrics", config.metrics_public ? Access::none : Access::monitor, [this](const net::Request&, const Principal&) {
    for (double s : store->take_write_latencies_s()) ctx.db_write_latency->observe(s);
    net::Response resp;
    resp.content_type = "text/plain; version=0.0.4; charset=utf-8";
    resp.body = metrics.render();
    return resp;
  });
}

void Service::Impl::add_websockets() {
  // Token: ?token=... or the subprotocol "bearer.<token>" beside "reach.v1".
  auto upgrade = [this](const net::Request& r, const std::string& kind) -> net::WsAccept {
    net::WsAccept a;
    try {
      const auto id = path_id(r);
      const bool known = kind == "session"       ? sessions->exists(id)
                         : kind == "experiment" ? experiments->exists(id)
                                                : store->calibration(id).has_value();
      const auto [token, offered_v1] = ws_credentials(r);
      const std::string who = client_address(r);
      if (token.empty()) {
        a.refusal = net::error_response(401, "auth.missing_token", "a WebSocket needs ?token= or the subprotocol bearer.<token>");
        return a;
      }
      const auto p = auth->verify(token);
      if (!p) {
        ++*auth_failures;
        if (limiter->blocked(who)) {
          a.refusal = net::error_response(429, "auth.rate_limited", "too many failed authentications from " + who);
          return a;
        }
        limiter->failed(who);
        a.refusal = net::error_response(401, "auth.invalid_token", "the token is not valid (unknown, revoked or malformed)");
        return a;
      }
      if (!known) {
        a.refusal = net::error_response(404, kind + ".not_found", "no " + kind + " with id " + std::to_string(id));
        return a;
      }
      a.accept = true;
      a.channel = kind + "/" + std::to_string(id);
      a.role = p->role;
      if (offered_v1) a.subprotocol = "reach.v1";
      a.greeting = kind == "session"       ? sessions->greeting(id, p->role)
                   : kind == "experiment" ? experiments->greeting(id, p->role)
                                          : calibrations->greeting(id, p->role);
    } catch (const ApiError& e) {
      a.refusal = net::error_response(e.status(), e.code(), e.what(), e.field());
    }
    return a;
  };
  auto channel_id = [](const std::shared_ptr<net::WsConnection>& c) {
    return std::stoll(c->channel().substr(c->channel().find('/') + 1));
  };
  net::WsRoute sess;
  sess.on_upgrade = [upgrade](const net::Request& r) { return upgrade(r, "session"); };
  sess.on_open = [this, channel_id](const std::shared_ptr<net::WsConnection>& c) { sessions->on_open(channel_id(c), c); };
  sess.on_message = [this, channel_id](const std::shared_ptr<net::WsConnection>& c, const std::string& text) {
    sessions->on_message(channel_id(c), c, text);
  };
  sess.on_close = [this, channel_id](const std::shared_ptr<net::WsConnection>& c) { sessions->on_close(channel_id(c), c); };
  server->websocket("/ws/sessions/{id}", sess);

  net::WsRoute cal;
  cal.on_upgrade = [upgrade](const net::Request& r) { return upgrade(r, "calibration"); };
  cal.on_message = [](const std::shared_ptr<net::WsConnection>& c, const std::string& text) {
    json reply = {{"type", "pong"}};
    try {
      const json m = json::parse(text);
      if (!m.is_object() || m.value("type", "") != "ping" || m.size() != 1)
        reply = error_message("ws.not_applicable", "a calibration channel takes only pings", "type");
    } catch (const json::exception&) {
      reply = error_message("request.malformed_json", "the message is not valid JSON", "");
    }
    c->send(wire_text(reply), net::Priority::reliable);
  };
  server->websocket("/ws/calibrations/{id}", cal);
  net::WsRoute exp;
  exp.on_upgrade = [upgrade](const net::Request& r) { return upgrade(r, "experiment"); };
  exp.on_message = cal.on_message;  // only pings
  server->websocket("/ws/experiments/{id}", exp);

  // The live EEG input (proto/eeg-stream.md): admin or operator, one bridge at a time.
  net::WsRoute eeg;
  eeg.on_upgrade = [this](const net::Request& r) {
    net::WsAccept a;
    const auto [token, offered_v1] = ws_credentials(r);
    const auto p = token.empty() ? std::nullopt : auth->verify(token);
    if (!p) {
      a.refusal = net::error_response(401, token.empty() ? "auth.missing_token" : "auth.invalid_token",
                                      "the EEG stream needs an operator's token");
      return a;
    }
    if (!p->can_write()) {
      a.refusal = net::error_response(403, "auth.forbidden", "role " + p->role + " may not stream EEG");
      return a;
    }
    a.accept = true;
    a.channel = "eeg";
    a.role = p->role;
    if (offered_v1) a.subprotocol = "reach.v1";
    return a;
  };
  eeg.on_open = [this](const std::shared_ptr<net::WsConnection>& c) {
    if (!stream.connect(c->id())) {
      c->send(wire_text(error_message("stream.busy", "another bridge is streaming", "")),
              net::Priority::reliable);
      c->close(1008, "another bridge is streaming");
      return;
    }
    log.info("eeg.bridge_connected", {{"connection", c->id()}});
  };
  auto answer = [this](const std::shared_ptr<net::WsConnection>& c, const eeg::stream::Status& st) {
    if (!st.ok() && st.code != "stream.busy") sessions->on_stream_error(st.code, st.message);
    if (!st.ok())
      c->send(wire_text(error_message(st.code, st.message, "")),
              net::Priority::reliable);
  };
  eeg.on_message = [this, answer](const std::shared_ptr<net::WsConnection>& c, const std::string& text) {
    const auto st = stream.on_text(c->id(), text);
    answer(c, st);
    if (st.ok()) {
      const auto info = stream.info();
      c->send(wire_text(json({{"type", "eeg.ready"}, {"srate_hz", info.srate_hz}, {"n_channels", info.channel_names.size()}})),
              net::Priority::reliable);
    }
  };
  eeg.on_binary = [this, answer](const std::shared_ptr<net::WsConnection>& c, const std::string& bytes) {
    answer(c, stream.on_binary(c->id(), bytes));
  };
  eeg.on_close = [this](const std::shared_ptr<net::WsConnection>& c) {
    stream.disconnect(c->id());
    log.info("eeg.bridge_disconnected", {{"connection", c->id()}});
  };
  server->websocket("/ws/eeg", eeg);
}


Service::Service(ServeConfig config, Logger& log) : impl_(std::make_unique<Impl>(std::move(config), log)) {}
Service::~Service() { shutdown(); }

void Service::start() {
  auto& m = *impl_;
  const fs::path var = m.config.var_dir();
  fs::create_directories(var);
  m.store = db::Store::open(m.config.db);
  const auto& rep = m.store->open_report();
  m.log.info("db.opened", {{"path", m.config.db},
                           {"schema_version", rep.schema_version},
                           {"migrated_from", rep.schema_version_before},
                           {"trials_aborted", rep.trials_aborted},
                           {"sessions_aborted", rep.sessions_aborted},
                           {"calibrations_failed", rep.calibrations_failed}});
  m.writer = std::make_unique<db::StepWriter>(*m.store, db::WriterParams{}, [&m](const db::DbError& e) {
    m.log.error("db.write_failed", {{"error", e.what()}, {"code", e.code()}});
    // Fail safe: nothing runs on while its data cannot be kept (the batch is retried meanwhile).
    if (auto* sessions = m.sessions_ptr.load()) sessions->on_store_failure(e.code(), e.what());
  });
  m.auth = std::make_unique<TokenAuth>(*m.store);
  m.limiter = std::make_unique<FailureLimiter>(m.config.auth_failures_per_minute);
  if (!m.auth->has_admin()) {
    const auto created = m.auth->create("admin", "created at first start");
    m.admin_token = created.token;
    const fs::path file = var / "admin.token";
    {
      std::ofstream out(file, std::ios::trunc);
      out << created.token << "\n";
    }
    ::chmod(file.c_str(), S_IRUSR | S_IWUSR);
    m.log.info("auth.admin_token_created", {{"file", file.string()}});
  }

  net::ServerConfig sc;
  sc.bind_address = m.config.bind;
  sc.port = m.config.port;
  sc.n_io_threads = m.config.io_threads;
  sc.n_worker_threads = m.config.worker_threads;
  sc.limits.allowed_origins = m.config.allowed_origins;
  sc.limits.ws_send_queue = m.config.ws_send_queue;
  sc.limits.ws_idle_timeout_s = m.config.ws_idle_timeout_s;
  // The network layer's messages join the service's log, at their level.
  sc.log = [&log = m.log](const std::string& level, const std::string& event, const std::string& message) {
    const json fields = {{"message", message}};
    if (level == "error") log.error(event, fields);
    else if (level == "warning") log.warning(event, fields);
    else if (level == "debug") log.debug(event, fields);
    else log.info(event, fields);
  };
  m.server = std::make_unique<net::Server>(sc);

  m.ctx.config = m.config;
  m.ctx.var_dir = var;
  m.ctx.store = m.store.get();
  m.ctx.writer = m.writer.get();
  m.ctx.server = m.server.get();
  m.ctx.metrics = &m.metrics;
  m.ctx.log = &m.log;
  m.ctx.stream = &m.stream;
  // Recordings a crash left as they were being written are made readable before anything runs.
  if (const int n = recover_recordings(m.ctx)) m.log.warning("recordings.recovered", {{"count", n}});
  m.ctx.decode_latency = &m.metrics.histogram("reach_decode_step_seconds", "Wall time of one decision step (decode + velocity law)", log_buckets(1e-5, 1.0, 20));
  m.ctx.realtime_decode_latency = &m.metrics.histogram("reach_realtime_decode_step_seconds",
                                                       "Wall time of one decision step of a realtime session", log_buckets(1e-5, 1.0, 20));
  m.ctx.step_jitter = &m.metrics.histogram("reach_realtime_step_jitter_seconds",
                                           "Realtime sessions: |wall time between two decision steps - 0.5 s|", log_buckets(1e-5, 1.0, 20));
  m.ctx.db_write_latency = &m.metrics.histogram("reach_db_write_seconds", "Wall time of one database write transaction", latency_buckets_s());
  m.ctx.steps_total = &m.metrics.counter("reach_steps_total", "Decision steps taken by all sessions");
  m.ctx.trials_total = &m.metrics.counter("reach_trials_total", "Trials ended (hit, failed or aborted)");
  m.ctx.alerts_total = &m.metrics.counter("reach_alerts_total", "Alerts raised by sessions");
  m.auth_failures = &m.metrics.counter("reach_auth_failures_total", "Requests refused for a missing or invalid token");
  m.sessions = std::make_unique<SessionManager>(m.ctx);
  m.sessions_ptr = m.sessions.get();
  m.calibrations = std::make_unique<CalibrationManager>(m.ctx);
  m.experiments = std::make_unique<ExperimentManager>(m.ctx);
  auto* server = m.server.get();
  auto* sessions = m.sessions.get();
  auto* calibrations = m.calibrations.get();
  auto* writer = m.writer.get();
  m.metrics.gauge_fn("reach_sessions_live", "Sessions created, running or paused", [sessions] { return sessions->live_count(); });
  m.metrics.gauge_fn("reach_sessions_in_memory", "Sessions held in memory (live, or finished and not yet reaped)",
                     [sessions] { return sessions->in_memory_count(); });
  m.metrics.gauge_fn("reach_calibrations_running", "Calibration jobs running", [calibrations] { return calibrations->running(); });
  m.metrics.gauge_fn("reach_ws_clients", "WebSocket connections open", [server] { return static_cast<double>(server->stats().ws_connections); });
  m.metrics.gauge_fn("reach_http_connections", "HTTP connections open", [server] { return static_cast<double>(server->stats().http_connections); });
  m.metrics.gauge_fn("reach_http_requests_total", "HTTP requests served", [server] { return static_cast<double>(server->stats().requests_total); }, true);
  m.metrics.gauge_fn("reach_ws_messages_sent_total", "WebSocket messages sent", [server] { return static_cast<double>(server->stats().ws_messages_sent); }, true);
  m.metrics.gauge_fn("reach_ws_frames_dropped_total", "State/arm frames dropped for slow WebSocket clients", [server] { return static_cast<double>(server->stats().ws_messages_dropped); }, true);
  m.metrics.gauge_fn("reach_ws_slow_closed_total", "WebSocket clients closed for falling behind", [server] { return static_cast<double>(server->stats().ws_slow_closed); }, true);
  m.metrics.gauge_fn("reach_db_pending_records", "Steps and events waiting for the database writer", [writer] { return static_cast<double>(writer->pending()); });
  m.metrics.gauge_fn("reach_db_dropped_records_total", "Steps and events dropped because the writer queue was full", [writer] { return static_cast<double>(writer->dropped()); }, true);

  m.add_routes();
  m.add_websockets();
  std::string web = m.config.web_root.empty() ? default_web_root() : m.config.web_root;
  if (!web.empty()) m.server->static_files("/", web, "index.html", {"/api/", "/ws/", "/metrics"});
  m.server->start();
  m.started = true;
  if (m.config.bind != "127.0.0.1" && m.config.bind != "::1" && m.config.bind != "localhost")
    m.log.warning("server.exposed", {{"bind", m.config.bind},
                                     {"message", "listening beyond loopback without TLS: put a TLS-terminating proxy in front (see docker-compose.yml)"}});
  m.log.info("server.started", {{"bind", m.config.bind}, {"port", m.server->port()}, {"web_root", web},
                                {"version", REACH_VERSION}});
  m.writer->enqueue(db::Event{0, std::nullopt, "info", "server.started", "listening on " + m.config.bind + ":" + std::to_string(m.server->port()),
                              json::object(), ""});
}

std::uint16_t Service::port() const { return impl_->server ? impl_->server->port() : 0; }
const std::optional<std::string>& Service::created_admin_token() const { return impl_->admin_token; }
const db::OpenReport& Service::open_report() const { return impl_->store->open_report(); }

void Service::shutdown() {
  auto& m = *impl_;
  if (!m.started || m.stopped) return;
  m.stopped = true;
  m.log.info("server.stopping");
  m.sessions_ptr = nullptr;
  if (m.sessions) m.sessions->shutdown();          // arms stopped, running trials aborted
  if (m.calibrations) m.calibrations->shutdown();  // running jobs end failed (server.shutdown)
  if (m.experiments) m.experiments->shutdown();    // stops after the running subject
  if (m.server) m.server->stop();
  if (m.writer) {
    m.writer->enqueue(db::Event{0, std::nullopt, "info", "server.stopped", "shut down cleanly", json::object(), ""});
    m.writer->flush();
  }
  m.sessions.reset();
  m.calibrations.reset();
  m.experiments.reset();
  m.writer.reset();
  m.log.info("server.stopped");
}

}  // namespace reach::service
