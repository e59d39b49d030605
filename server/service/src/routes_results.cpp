// Results: trials with their steps (JSON and CSV), the per-method summary, experiments, events.
#include "service_impl.hpp"

#include "reach/service/experiments.hpp"
#include "reach/service/views.hpp"

namespace reach::service {

using nlohmann::json;
namespace fs = std::filesystem;

void Service::Impl::add_result_routes(const std::string& api) {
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
  // Experiments: the paper's study on a virtual cohort, stored like any sessions.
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
}

}  // namespace reach::service
