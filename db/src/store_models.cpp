// Models: versions 1, 2, ... per subject, at most one active (the partial unique index
// models_one_active holds the database to it).
#include "store_impl.hpp"

namespace reach::db {

namespace {

const Columns<Model> model_columns = {
    {"id", &Model::id}, {"subject_id", &Model::subject_id}, {"version", &Model::version},
    {"active", &Model::active}, {"calibration_id", &Model::calibration_id}, {"model", &Model::model},
    {"created_utc", &Model::created_utc}};

}  // namespace

Model Store::insert_model(std::int64_t subject_id, std::optional<std::int64_t> calibration_id,
                          const nlohmann::json& model, bool activate) {
  require(!model.is_null(), "model", "null", "a model JSON document");
  return impl_->write("insert_model", [&] {
    Model m{.subject_id = subject_id, .active = activate, .calibration_id = calibration_id, .model = model,
            .created_utc = utc_now()};
    {
      auto u = impl_->q("SELECT COALESCE(MAX(version), 0) + 1 FROM models WHERE subject_id = ?1", "insert_model");
      u->bind(1, subject_id);
      u->step();
      m.version = u->i32(0);
    }
    if (activate)
      impl_->q("UPDATE models SET active = 0 WHERE subject_id = ?1 AND active = 1", "insert_model")
          ->bind(1, subject_id).run();
    return impl_->insert("models", model_columns, m, "insert_model");
  });
}

std::optional<Model> Store::model(std::int64_t id) {
  return impl_->read([&] { return impl_->by_id(model_columns, "models", id); });
}

std::vector<Model> Store::models(std::int64_t subject_id) {
  return impl_->read([&] {
    return impl_->all_with(model_columns, "models", "WHERE subject_id = ?1 ORDER BY version", subject_id, "models");
  });
}

std::optional<Model> Store::active_model(std::int64_t subject_id) {
  return impl_->read([&] {
    return impl_->one_with(model_columns, "models", "WHERE subject_id = ?1 AND active = 1", subject_id, "active_model");
  });
}

bool Store::activate_model(std::int64_t subject_id, std::int64_t model_id) {
  return impl_->write("activate_model", [&] {
    const auto m = impl_->by_id(model_columns, "models", model_id);
    if (!m || m->subject_id != subject_id) return false;
    impl_->q("UPDATE models SET active = 0 WHERE subject_id = ?1 AND active = 1 AND id <> ?2", "activate_model")
        ->bind(1, subject_id).bind(2, model_id).run();
    impl_->q("UPDATE models SET active = 1 WHERE id = ?1", "activate_model")->bind(1, model_id).run();
    return true;
  });
}

}  // namespace reach::db
