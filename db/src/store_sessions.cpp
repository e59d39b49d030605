// Sessions and their trials.
#include "store_impl.hpp"

namespace reach::db {

namespace {

const Columns<Session> session_columns = {
    {"id", &Session::id}, {"subject_id", &Session::subject_id}, {"model_id", &Session::model_id},
    {"state", &Session::state}, {"config", &Session::config}, {"error", &Session::error},
    {"created_utc", &Session::created_utc}, {"started_utc", &Session::started_utc},
    {"ended_utc", &Session::ended_utc}, {"recording_id", &Session::recording_id}, {"owner", &Session::owner}};

// "index" is an SQL keyword, hence trial_index.
const Columns<Trial> trial_columns = {
    {"id", &Trial::id}, {"session_id", &Trial::session_id}, {"subject_id", &Trial::subject_id},
    {"method", &Trial::method}, {"task", &Trial::task}, {"trial_index", &Trial::index},
    {"attempt", &Trial::attempt}, {"status", &Trial::status}, {"targets", &Trial::targets},
    {"metrics", &Trial::metrics}, {"start_t_s", &Trial::start_t_s}, {"end_t_s", &Trial::end_t_s},
    {"created_utc", &Trial::created_utc}};

}  // namespace

// --- sessions ---------------------------------------------------------------------------------
Session Store::insert_session(std::int64_t subject_id, std::optional<std::int64_t> model_id,
                              const nlohmann::json& config) {
  return impl_->write("insert_session", [&] {
    Session s;
    s.subject_id = subject_id;
    s.model_id = model_id;
    s.config = detail::or_object(config);
    s.created_utc = utc_now();
    s.owner = impl_->owner();
    return impl_->insert("sessions", session_columns, s, "insert_session");
  });
}

std::optional<Session> Store::session(std::int64_t id) {
  return impl_->read([&] { return impl_->by_id(session_columns, "sessions", id); });
}

Page<Session> Store::sessions(std::optional<std::int64_t> subject_id, const PageRequest& page) {
  return impl_->list(session_columns, "sessions", page, "subject_id", subject_id);
}

void Store::set_session_state(std::int64_t id, const std::string& state, const nlohmann::json& error) {
  detail::require_one_of("state", state, {"created", "running", "paused", "stopped", "finished", "aborted", "failed"});
  impl_->write("set_session_state", [&] {
    impl_->q("UPDATE sessions SET state = ?2,"
             " started_utc = CASE WHEN ?2 = 'running' THEN COALESCE(started_utc, ?3) ELSE started_utc END,"
             " ended_utc = CASE WHEN ?2 IN ('stopped', 'finished', 'aborted', 'failed') THEN ?3 ELSE ended_utc END,"
             " error = COALESCE(?4, error) WHERE id = ?1",
             "set_session_state")
        ->bind(1, id).bind(2, state).bind(3, utc_now()).bind(4, error).run();
    impl_->require_changed("set_session_state", "session", id);
  });
}

bool Store::subject_has_live_session(std::int64_t subject_id) {
  return impl_->read([&] {
    auto u = impl_->q("SELECT COUNT(*) FROM sessions WHERE subject_id = ?1 AND state IN ('created', 'running', 'paused')",
                      "subject_has_live_session");
    u->bind(1, subject_id);
    u->step();
    return u->i64(0) != 0;
  });
}

// --- trials -----------------------------------------------------------------------------------
Trial Store::insert_trial(const Trial& t) {
  detail::require_one_of("method", t.method, {"proposed", "dav", "dv"});
  detail::require_one_of("task", t.task, {"single", "multi"});
  detail::require_one_of("status", t.status, {"running", "hit", "failed", "aborted"});
  return impl_->write("insert_trial", [&] {
    {
      // The trial's subject must be its session's, or delete_subject would leave strays.
      auto u = impl_->q("SELECT subject_id FROM sessions WHERE id = ?1", "insert_trial");
      u->bind(1, t.session_id);
      if (!u->step()) throw DbError("constraint", "insert_trial: no session " + std::to_string(t.session_id));
      if (u->i64(0) != t.subject_id)
        throw DbError("constraint", "insert_trial: session " + std::to_string(t.session_id) + " belongs to subject " +
                                        std::to_string(u->i64(0)) + ", not " + std::to_string(t.subject_id));
    }
    Trial row = t;
    if (row.targets.is_null()) row.targets = nlohmann::json::array();
    row.created_utc = utc_now();
    return impl_->insert("trials", trial_columns, row, "insert_trial");
  });
}

void Store::finish_trial(std::int64_t id, const std::string& status, const nlohmann::json& metrics, double end_t_s) {
  detail::require_one_of("status", status, {"hit", "failed", "aborted"});
  impl_->write("finish_trial", [&] {
    impl_->q("UPDATE trials SET status = ?2, metrics = ?3, end_t_s = ?4 WHERE id = ?1", "finish_trial")
        ->bind(1, id).bind(2, status).bind(3, metrics).bind(4, end_t_s).run();
    impl_->require_changed("finish_trial", "trial", id);
  });
}

std::optional<Trial> Store::trial(std::int64_t id) {
  return impl_->read([&] { return impl_->by_id(trial_columns, "trials", id); });
}

Page<Trial> Store::trials(const TrialFilter& f, const PageRequest& page) {
  detail::check_page(page);
  // Only the given filters appear in the SQL, so each combination gets an index-friendly plan
  // (and its own cached statement).
  std::string where = "WHERE id > ?1";
  if (f.subject_id) where += " AND subject_id = ?2";
  if (f.session_id) where += " AND session_id = ?3";
  if (f.method) where += " AND method = ?4";
  if (f.task) where += " AND task = ?5";
  if (f.status) where += " AND status = ?6";
  where += " ORDER BY id LIMIT ?7";
  return impl_->read([&] {
    auto u = impl_->q(detail::select_sql(trial_columns, "trials", where), "trials");
    u->bind(1, page.after_id);
    if (f.subject_id) u->bind(2, *f.subject_id);
    if (f.session_id) u->bind(3, *f.session_id);
    if (f.method) u->bind(4, *f.method);
    if (f.task) u->bind(5, *f.task);
    if (f.status) u->bind(6, *f.status);
    return impl_->page(std::move(u), page, 7, trial_columns);
  });
}

}  // namespace reach::db
