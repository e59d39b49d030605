// Recordings: uploads (streamed to disk, hashed in blocks, read by their header), lists, exports as GDF/EDF+/BDF+, deletion.
#include "service_impl.hpp"

#include <atomic>
#include <filesystem>
#include <fstream>

#include "reach/eeg/biosig_reader.hpp"
#include "reach/eeg/biosig_writer.hpp"
#include "reach/eeg/raw_recording.hpp"
#include "reach/service/calibrations.hpp"
#include "reach/service/recordings.hpp"
#include "reach/service/sessions.hpp"
#include "reach/service/views.hpp"

namespace reach::service {

using nlohmann::json;
namespace fs = std::filesystem;

void Service::Impl::add_recording_routes(const std::string& api) {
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
    require_recording_here(ctx, *rec);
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
    require_recording_here(ctx, *rec);  // its files go with its row, by the server that holds them
    store->delete_recording(id);
    std::error_code ec;
    for (const auto& f : recording_files(ctx.var_dir, *rec)) fs::remove(f, ec);
    log.info("recording.deleted", {{"recording_id", id}, {"bytes", rec->bytes}});
    return json_response(204, nullptr);
  });
}

}  // namespace reach::service
