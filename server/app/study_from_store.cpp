#include "study_from_store.hpp"

#include <algorithm>
#include <map>
#include <optional>
#include <set>

#include <nlohmann/json.hpp>

#include "reach/db/store.hpp"
#include "reach/service/views.hpp"

namespace reach::app {
namespace {

using nlohmann::json;

double number_or(const json& j, const char* key, double fallback) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : fallback;
}
int integer_or(const json& j, const char* key, int fallback) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number_integer() ? it->get<int>() : fallback;
}

template <class T, class F> std::vector<T> all_pages(F&& page_of) {
  std::vector<T> out;
  db::PageRequest req;
  req.limit = 500;
  for (;;) {
    db::Page<T> p = page_of(req);
    out.insert(out.end(), std::make_move_iterator(p.items.begin()), std::make_move_iterator(p.items.end()));
    if (!p.next) return out;
    req.after_id = *p.next;
  }
}

study::TrialRow trial_row(const db::Trial& t, const std::string& subject, int order) {
  study::TrialRow r;
  static_cast<task::TrialMetrics&>(r) = service::metrics_from_json(t.metrics);
  r.status = t.status;  // the trial's own column: an aborted trial's metrics may be absent
  r.subject = subject;
  r.method = t.method;
  r.task = t.task;
  r.order = order;
  r.trial_index = t.index;
  r.attempt = t.attempt;
  return r;
}

study::StepRow step_row(const db::Step& s, const study::TrialRow& t) {
  study::StepRow r;
  static_cast<core::Step&>(r) = s;
  r.subject = t.subject;
  r.method = t.method;
  r.task = t.task;
  r.trial_index = t.trial_index;  // the store keeps them on the trial
  r.attempt = t.attempt;
  return r;
}

}  // namespace

study::ReportInputs report_inputs_from_store(db::Store& store) {
  study::ReportInputs in;
  const auto subjects = all_pages<db::Subject>([&](const db::PageRequest& p) { return store.subjects(p); });
  for (const db::Subject& subj : subjects) {
    const auto sessions = all_pages<db::Session>([&](const db::PageRequest& p) { return store.sessions(subj.id, p); });
    // Method order: by the first session of each method (sessions come in ascending id).
    std::vector<std::string> order;
    std::optional<std::int64_t> model_id;
    std::uint64_t subject_seed = 0;
    for (const db::Session& s : sessions) {
      const std::string method = s.config.value("method", std::string());
      if (!method.empty() && std::find(order.begin(), order.end(), method) == order.end()) order.push_back(method);
      if (!model_id && s.model_id) model_id = s.model_id;
      const json source = s.config.value("source", json::object());
      if (source.value("kind", std::string()) == "virtual" && source.contains("subject_seed") &&
          source["subject_seed"].is_number_unsigned())
        subject_seed = source["subject_seed"].get<std::uint64_t>();
    }
    db::TrialFilter f;
    f.subject_id = subj.id;
    const auto trials = all_pages<db::Trial>([&](const db::PageRequest& p) { return store.trials(f, p); });
    bool any = false;
    for (const db::Trial& t : trials) {
      if (t.status == "running") continue;
      const auto pos = std::find(order.begin(), order.end(), t.method);
      const study::TrialRow row = trial_row(t, subj.code, static_cast<int>(pos - order.begin()));
      for (const db::Step& s : store.steps(t.id)) in.steps.push_back(step_row(s, row));
      in.trials.push_back(row);
      any = true;
    }
    if (!any) continue;
    // The calibration behind the sessions: the model they used and its calibration report, or
    // (experiments the server ran store no model) the subject's newest finished calibration.
    std::optional<db::Model> model = model_id ? store.model(*model_id) : std::nullopt;
    std::optional<db::Calibration> cal;
    if (model && model->calibration_id) cal = store.calibration(*model->calibration_id);
    if (!model) {
      for (const db::Calibration& c : all_pages<db::Calibration>([&](const db::PageRequest& p) { return store.calibrations(subj.id, p); }))
        if (c.status == "done" && c.report.is_object()) cal = c;
    }
    if (!model && !cal) continue;  // nothing says what v_cons its sessions had
    study::SubjectRow sr;
    sr.subject = subj.code;
    sr.subject_seed = subject_seed;
    for (const auto& m : order) sr.method_order += (sr.method_order.empty() ? "" : ",") + m;
    const json report = cal && cal->report.is_object() ? cal->report : json::object();
    if (model) {
      const json b = model->model.value("brightness", json::object());
      const json sp = model->model.value("speed", json::object());
      sr.brightness_accuracy = number_or(b, "accuracy", 0.0);
      sr.n_components = integer_or(b, "K", 0);
      sr.sigma = number_or(b, "sigma", 0.0);
      sr.d_m = number_or(sp, "d_m", 0.0);
      sr.v_cons_px_s = number_or(sp, "v_cons_px_s", 0.0);
    } else {  // the calibration report's keys (calib::report_to_json)
      sr.brightness_accuracy = number_or(report, "brightness_accuracy", 0.0);
      sr.n_components = integer_or(report, "K", 0);
      sr.sigma = number_or(report, "sigma", 0.0);
      sr.d_m = number_or(report, "d_m", 0.0);
      sr.v_cons_px_s = number_or(report, "v_cons", 0.0);
    }
    sr.cca_accuracy = number_or(report, "cca_accuracy", 0.0);
    if (const auto it = report.find("features"); it != report.end() && it->is_object()) {
      sr.n_high = static_cast<int>(it->value("high", json::array()).size());
      sr.n_low = static_cast<int>(it->value("low", json::array()).size());
    }
    in.subjects.push_back(sr);
  }
  return in;
}

}  // namespace reach::app
