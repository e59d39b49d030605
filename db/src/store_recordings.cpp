// Recordings: the rows of the EEG files kept under var/ (the files are the caller's).
#include "store_impl.hpp"

namespace reach::db {

namespace {

const Columns<Recording> recording_columns = {
    {"id", &Recording::id}, {"subject_id", &Recording::subject_id}, {"origin", &Recording::origin},
    {"format", &Recording::format}, {"path", &Recording::path}, {"bytes", &Recording::bytes},
    {"sha256_hex", &Recording::sha256_hex}, {"srate_hz", &Recording::srate_hz},
    {"n_channels", &Recording::n_channels}, {"n_samples", &Recording::n_samples}, {"meta", &Recording::meta},
    {"created_utc", &Recording::created_utc}, {"owner", &Recording::owner}};

}  // namespace

Recording Store::insert_recording(const Recording& r) {
  detail::require_one_of("origin", r.origin, {"calibration", "upload", "session"});
  return impl_->write("insert_recording", [&] {
    Recording row = r;
    row.meta = detail::or_object(r.meta);
    row.created_utc = utc_now();
    row.owner = impl_->owner();
    return impl_->insert("recordings", recording_columns, row, "insert_recording");
  });
}

void Store::finish_recording(const Recording& r) {
  impl_->write("finish_recording", [&] {
    impl_->q("UPDATE recordings SET bytes = ?2, sha256_hex = ?3, n_samples = ?4, meta = ?5 WHERE id = ?1",
             "finish_recording")
        ->bind(1, r.id).bind(2, r.bytes).bind(3, r.sha256_hex).bind(4, r.n_samples).bind(5, detail::or_object(r.meta))
        .run();
  });
}

bool Store::delete_recording(std::int64_t id) {
  return impl_->write("delete_recording", [&] {
    impl_->q("DELETE FROM recordings WHERE id = ?1", "delete_recording")->bind(1, id).run();
    return impl_->changes() > 0;
  });
}

std::int64_t Store::recordings_bytes() {
  return impl_->read([&] {
    auto u = impl_->q("SELECT COALESCE(SUM(bytes), 0) FROM recordings", "recordings_bytes");
    u->step();
    return u->i64(0);
  });
}

std::vector<Recording> Store::unfinished_recordings() {
  // json_extract is SQLite's; the PostgreSQL migrations define the same function on jsonb.
  return impl_->read([&] {
    return impl_->all(impl_->q(detail::select_sql(recording_columns, "recordings",
                                                  "WHERE json_extract(meta, '$.status') = 'recording' ORDER BY id"),
                               "unfinished_recordings"),
                      recording_columns);
  });
}

void Store::set_session_recording(std::int64_t session_id, std::int64_t recording_id) {
  impl_->write("set_session_recording", [&] {
    impl_->q("UPDATE sessions SET recording_id = ?2 WHERE id = ?1", "set_session_recording")
        ->bind(1, session_id).bind(2, recording_id).run();
  });
}

std::optional<Recording> Store::recording(std::int64_t id) {
  return impl_->read([&] { return impl_->by_id(recording_columns, "recordings", id); });
}

Page<Recording> Store::recordings(std::int64_t subject_id, const PageRequest& page) {
  return impl_->list(recording_columns, "recordings", page, "subject_id", subject_id);
}

}  // namespace reach::db
