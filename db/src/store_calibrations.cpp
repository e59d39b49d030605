// Calibrations and experiments: jobs that run, report progress, and finish done or failed.
#include "store_impl.hpp"

namespace reach::db {

namespace {

const Columns<Calibration> calibration_columns = {
    {"id", &Calibration::id}, {"subject_id", &Calibration::subject_id}, {"status", &Calibration::status},
    {"request", &Calibration::request}, {"progress", &Calibration::progress},
    {"report", &Calibration::report}, {"model_id", &Calibration::model_id},
    {"recording_id", &Calibration::recording_id}, {"error", &Calibration::error},
    {"created_utc", &Calibration::created_utc}, {"finished_utc", &Calibration::finished_utc},
    {"owner", &Calibration::owner}};

const Columns<Experiment> experiment_columns = {
    {"id", &Experiment::id}, {"status", &Experiment::status}, {"request", &Experiment::request},
    {"progress", &Experiment::progress}, {"summary", &Experiment::summary}, {"error", &Experiment::error},
    {"created_utc", &Experiment::created_utc}, {"finished_utc", &Experiment::finished_utc},
    {"owner", &Experiment::owner}};

// A new job row: running, its request, no progress yet, owned by the server that runs it.
template <class Job> Job new_job(const nlohmann::json& request, std::optional<std::string> owner) {
  Job j;
  j.request = detail::or_object(request);
  j.created_utc = utc_now();
  j.owner = std::move(owner);
  return j;
}

}  // namespace

void Store::Impl::update_progress(const char* table, const char* what, std::int64_t id,
                                  const nlohmann::json& progress, std::string_view op) {
  write(op, [&] {
    q(std::string("UPDATE ") + table + " SET progress = ?2 WHERE id = ?1", op)
        ->bind(1, id).bind(2, detail::or_object(progress)).run();
    require_changed(op, what, id);
  });
}

// --- calibrations -----------------------------------------------------------------------------
Calibration Store::insert_calibration(std::int64_t subject_id, const nlohmann::json& request) {
  return impl_->write("insert_calibration", [&] {
    auto c = new_job<Calibration>(request, impl_->owner());
    c.subject_id = subject_id;
    return impl_->insert("calibrations", calibration_columns, c, "insert_calibration");
  });
}

std::optional<Calibration> Store::calibration(std::int64_t id) {
  return impl_->read([&] { return impl_->by_id(calibration_columns, "calibrations", id); });
}

Page<Calibration> Store::calibrations(std::int64_t subject_id, const PageRequest& page) {
  return impl_->list(calibration_columns, "calibrations", page, "subject_id", subject_id);
}

void Store::update_calibration_progress(std::int64_t id, const nlohmann::json& progress) {
  impl_->update_progress("calibrations", "calibration", id, progress, "update_calibration_progress");
}

void Store::finish_calibration(std::int64_t id, const std::string& status, const nlohmann::json& report,
                               std::optional<std::int64_t> model_id, std::optional<std::int64_t> recording_id,
                               const nlohmann::json& error) {
  detail::require_one_of("status", status, {"done", "failed"});
  impl_->write("finish_calibration", [&] {
    impl_->q("UPDATE calibrations SET status = ?2, report = ?3, model_id = ?4, recording_id = ?5, error = ?6,"
             " finished_utc = ?7 WHERE id = ?1",
             "finish_calibration")
        ->bind(1, id).bind(2, status).bind(3, report).bind(4, model_id).bind(5, recording_id).bind(6, error)
        .bind(7, utc_now()).run();
    impl_->require_changed("finish_calibration", "calibration", id);
  });
}

// --- experiments ------------------------------------------------------------------------------
Experiment Store::insert_experiment(const nlohmann::json& request) {
  return impl_->write("insert_experiment", [&] {
    return impl_->insert("experiments", experiment_columns, new_job<Experiment>(request, impl_->owner()), "insert_experiment");
  });
}

std::optional<Experiment> Store::experiment(std::int64_t id) {
  return impl_->read([&] { return impl_->by_id(experiment_columns, "experiments", id); });
}

Page<Experiment> Store::experiments(const PageRequest& page) {
  return impl_->list(experiment_columns, "experiments", page);
}

void Store::update_experiment_progress(std::int64_t id, const nlohmann::json& progress) {
  impl_->update_progress("experiments", "experiment", id, progress, "update_experiment_progress");
}

void Store::finish_experiment(std::int64_t id, const std::string& status, const nlohmann::json& summary,
                              const nlohmann::json& error) {
  detail::require_one_of("status", status, {"done", "failed"});
  impl_->write("finish_experiment", [&] {
    impl_->q("UPDATE experiments SET status = ?2, summary = ?3, error = ?4, finished_utc = ?5 WHERE id = ?1",
             "finish_experiment")
        ->bind(1, id).bind(2, status).bind(3, summary).bind(4, error).bind(5, utc_now()).run();
    impl_->require_changed("finish_experiment", "experiment", id);
  });
}

}  // namespace reach::db
