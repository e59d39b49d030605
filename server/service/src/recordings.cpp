#include "reach/service/recordings.hpp"

#include "cluster.hpp"

#include <filesystem>

#include "reach/core/errors.hpp"
#include "reach/service/api_util.hpp"
#include "reach/service/auth.hpp"

namespace reach::service {

namespace fs = std::filesystem;
using nlohmann::json;

void require_recording_here(ServiceContext& ctx, const db::Recording& rec, const std::string& field) {
  if (!rec.owner || *rec.owner == ctx.server_id) return;
  throw elsewhere(*ctx.store, "recording.elsewhere", "the files of recording " + std::to_string(rec.id) + " are kept by",
                  *rec.owner, "use it there", field);
}

void require_recording_space(ServiceContext& ctx) {
  const double cap_bytes = ctx.config.max_recordings_gib * 1024.0 * 1024.0 * 1024.0;
  if (cap_bytes <= 0) return;
  const auto used = ctx.store->recordings_bytes();
  if (static_cast<double>(used) >= cap_bytes)
    throw ApiError(507, "recordings.full",
                   "the recordings use " + std::to_string(used / (1024 * 1024)) + " MiB, at or over max_recordings_gib (" +
                       std::to_string(ctx.config.max_recordings_gib) +
                       " GiB): delete recordings (DELETE /recordings/{id}) or raise the cap; nothing runs unrecorded");
}

KeptRecording::KeptRecording(ServiceContext& ctx, std::int64_t subject_id, const std::string& origin, const std::string& name,
                             const eeg::SourceInfo& info, json extra)
    : ctx_(ctx) {
  const fs::path dir = ctx.var_dir / "recordings";
  fs::create_directories(dir);
  writer_ = std::make_unique<eeg::RawRecordingWriter>(dir / (name + ".json"), info, extra);
  db::Recording r;
  r.subject_id = subject_id;
  r.origin = origin;
  r.format = "reach-f32";
  r.path = "recordings/" + name + ".json";
  r.bytes = 0;
  r.sha256_hex = std::string(64, '0');  // until finish()
  r.srate_hz = info.srate_hz;
  r.n_channels = static_cast<int>(info.channel_names.size());
  r.n_samples = 0;
  r.meta = extra;
  r.meta["channel_names"] = info.channel_names;
  r.meta["source_name"] = info.name;
  r.meta["status"] = "recording";
  try {
    row_ = ctx.store->insert_recording(r);
  } catch (...) {
    writer_->close();
    std::error_code ec;
    for (const auto& p : {writer_->json_path(), writer_->samples_path(), eeg::with_extension(writer_->json_path(), ".events.jsonl")})
      fs::remove(p, ec);
    throw;
  }
}

KeptRecording::~KeptRecording() { finish(); }

void KeptRecording::marker(int code, const std::string& label, std::int64_t duration_samples) {
  if (done_) return;
  writer_->add_event({writer_->end_sample(), code, duration_samples, label});
}

void KeptRecording::finish(const json& extra) {
  if (done_) return;
  done_ = true;
  try {
    writer_->close(extra);
    db::Recording r = row_;
    r.bytes = writer_->bytes();
    r.sha256_hex = file_sha256_hex(writer_->samples_path());
    r.n_samples = r.n_channels > 0 ? r.bytes / (4 * r.n_channels) : 0;
    r.meta["status"] = "complete";
    for (auto it = extra.begin(); it != extra.end(); ++it) r.meta[it.key()] = it.value();
    ctx_.store->finish_recording(r);
    ctx_.log->info("recording.kept", {{"recording_id", r.id}, {"bytes", r.bytes}, {"n_samples", r.n_samples}});
  } catch (const std::exception& e) {
    ctx_.log->error("recording.not_finished", {{"recording_id", row_.id}, {"error", e.what()}});
  }
}

void KeptRecording::discard() {
  if (done_) return;
  done_ = true;
  std::error_code ec;
  try {
    writer_->close();
  } catch (...) {
  }
  for (const auto& p : {writer_->json_path(), writer_->samples_path(), eeg::with_extension(writer_->json_path(), ".events.jsonl")})
    fs::remove(p, ec);
  try {
    ctx_.store->delete_recording(row_.id);
  } catch (const std::exception& e) {
    ctx_.log->error("recording.not_deleted", {{"recording_id", row_.id}, {"error", e.what()}});
  }
}

std::vector<fs::path> recording_files(const fs::path& var_dir, const db::Recording& r) {
  const fs::path stored = var_dir / r.path;
  if (r.format != "reach-f32") return {stored};
  return {eeg::with_extension(stored, ".json"), eeg::with_extension(stored, ".f32"), eeg::with_extension(stored, ".events.jsonl")};
}

int recover_recordings(ServiceContext& ctx) {
  int n = 0;
  for (db::Recording r : ctx.store->unfinished_recordings()) {
    const fs::path json_path = ctx.var_dir / r.path;
    try {
      eeg::recover_raw(json_path);
      const fs::path f32 = eeg::with_extension(json_path, ".f32");
      r.bytes = static_cast<std::int64_t>(fs::file_size(f32));
      r.sha256_hex = file_sha256_hex(f32);
      r.n_samples = r.n_channels > 0 ? r.bytes / (4 * r.n_channels) : 0;
      r.meta["status"] = "complete";
      r.meta["recovered"] = true;
      ctx.store->finish_recording(r);
      ctx.log->warning("recording.recovered", {{"recording_id", r.id}, {"n_samples", r.n_samples}});
      ++n;
    } catch (const std::exception& e) {
      ctx.log->error("recording.not_recovered", {{"recording_id", r.id}, {"path", r.path}, {"error", e.what()}});
    }
  }
  return n;
}

}  // namespace reach::service
