#include "reach/service/experiments.hpp"

#include "cluster.hpp"

#include <chrono>
#include <map>
#include <set>
#include <sstream>

#include "reach/service/api_util.hpp"
#include "reach/service/scheduling.hpp"
#include "reach/service/views.hpp"
#include "reach/study/analysis.hpp"
#include "reach/study/protocol.hpp"
#include "reach/study/report.hpp"

namespace reach::service {

using nlohmann::json;

struct ExperimentManager::Job {
  std::int64_t id = 0;
  study::StudyConfig config;
  std::atomic<bool> cancel{false};
  std::atomic<bool> done{false};
  std::mutex mutex;
  json last_progress;
  std::thread thread;
};

json experiment_json(const db::Experiment& e) {
  return {{"id", e.id},
          {"status", e.status},
          {"request", e.request},
          {"progress", e.progress},
          {"summary", e.summary},
          {"error", e.error},
          {"created_utc", e.created_utc},
          {"finished_utc", opt(e.finished_utc)},
          {"owner", opt(e.owner)},
          {"ws", "/ws/experiments/" + std::to_string(e.id)}};
}

namespace {

// One simulated subject into the store: a subject, one finished session per (method, task),
// its trials with metrics and their steps.
void store_subject(db::Store& store, std::int64_t experiment_id, const study::SubjectData& d, std::uint64_t seed) {
  std::ostringstream code, notes;  // (streams: GCC 12 warns falsely on these string sums)
  code << 'E' << experiment_id << '-' << d.info.subject;
  notes << "virtual subject " << d.info.subject_seed << " of experiment " << experiment_id << " (method order "
        << d.info.method_order << ")";
  const db::Subject subject = store.insert_subject(code.str(), notes.str());
  std::map<std::pair<std::string, std::string>, std::int64_t> sessions;  // (method, task) → id
  std::map<std::tuple<std::string, std::string, int, int>, std::int64_t> trial_ids;
  std::map<std::tuple<std::string, std::string, int, int>, std::vector<db::Step>> steps;
  for (const auto& s : d.steps) {
    db::Step st;
    static_cast<core::Step&>(st) = s;
    steps[{s.method, s.task, s.trial_index, s.attempt}].push_back(st);
  }
  // The targets of each (method, task) session, per trial index, from its steps.
  auto targets_of = [&](const study::TrialRow& t) {
    json targets = json::array();
    std::set<std::pair<double, double>> seen;
    for (const auto& st : steps[{t.method, t.task, t.trial_index, t.attempt}])
      if (seen.insert({st.target_x_px, st.target_y_px}).second) targets.push_back(json::array({st.target_x_px, st.target_y_px}));
    return targets;
  };
  std::map<std::pair<std::string, std::string>, std::map<int, json>> session_targets;
  for (const auto& t : d.trials) {
    auto& per = session_targets[{t.method, t.task}];
    if (!per.count(t.trial_index)) {
      const json tg = targets_of(t);
      per[t.trial_index] = t.task == "single" ? (tg.empty() ? json::array({0, 0}) : tg[0]) : tg;
    }
  }
  for (const auto& t : d.trials) {
    const auto key = std::make_pair(t.method, t.task);
    if (!sessions.count(key)) {
      json targets = json::array();
      for (const auto& [index, tg] : session_targets[key]) targets.push_back(tg);
      const json config = {{"experiment_id", experiment_id}, {"subject_id", subject.id}, {"model_id", nullptr},
                           {"method", t.method},             {"task", t.task},          {"targets", targets},
                           {"n_trials", targets.size()},     {"source", {{"kind", "virtual"}, {"subject_seed", d.info.subject_seed}}},
                           {"robot", "sim"},                 {"pace", "fast"},
                           {"seed", seed},                   {"autostart", true}};
      const auto s = store.insert_session(subject.id, std::nullopt, config);
      store.set_session_state(s.id, "running");
      sessions[key] = s.id;
    }
    auto& trial_steps = steps[{t.method, t.task, t.trial_index, t.attempt}];
    db::Trial rec;
    rec.session_id = sessions[key];
    rec.subject_id = subject.id;
    rec.method = t.method;
    rec.task = t.task;
    rec.index = t.trial_index;
    rec.attempt = t.attempt;
    rec.targets = targets_of(t);  // in the order the steps met them
    const auto inserted = store.insert_trial(rec);
    for (auto& st : trial_steps) st.trial_id = inserted.id;
    store.insert_steps(trial_steps);
    store.finish_trial(inserted.id, t.status, metrics_json(t), trial_steps.empty() ? 0.0 : trial_steps.back().t_s);
  }
  for (const auto& [key, id] : sessions) store.set_session_state(id, "finished");
}

}  // namespace

ExperimentManager::ExperimentManager(ServiceContext& ctx) : ctx_(ctx) {}
ExperimentManager::~ExperimentManager() { shutdown(); }

int ExperimentManager::running() {
  std::lock_guard lock(mutex_);
  int n = 0;
  for (auto& j : jobs_) n += j->done ? 0 : 1;
  return n;
}

bool ExperimentManager::exists(std::int64_t id) { return ctx_.store->experiment(id).has_value(); }

json ExperimentManager::get(std::int64_t id) {
  const auto e = ctx_.store->experiment(id);
  if (!e) throw not_found("experiment", id);
  return experiment_json(*e);
}

json ExperimentManager::create(const json& body) {
  BodyReader b(body);
  auto job = std::make_shared<Job>();
  job->config.subjects = static_cast<int>(b.integer("subjects", 1, 20));
  job->config.seed = static_cast<std::uint64_t>(b.opt_integer("seed", 0, INT64_MAX).value_or(1));
  job->config.window_s = b.number("window_s", 0.5, 4.0, 1.0);
  b.finish();
  job->config.jobs = 1;  // background work: one subject at a time (results do not depend on it)
  if (running() > 0) throw ApiError(409, "experiment.conflict", "an experiment is running already; wait for it to end");
  const json request = {{"subjects", job->config.subjects}, {"seed", job->config.seed}, {"window_s", job->config.window_s}};
  const auto rec = ctx_.store->insert_experiment(request);
  job->id = rec.id;
  ctx_.store->update_experiment_progress(rec.id, {{"subjects_done", 0}, {"subjects", job->config.subjects}, {"fraction", 0.0}});
  {
    std::lock_guard lock(mutex_);
    for (auto it = jobs_.begin(); it != jobs_.end();) {
      if ((*it)->done) {
        if ((*it)->thread.joinable()) (*it)->thread.join();
        it = jobs_.erase(it);
      } else {
        ++it;
      }
    }
    jobs_.push_back(job);
    job->thread = std::thread([this, job] { run(job); });
  }
  ctx_.log->info("experiment.started", {{"experiment_id", rec.id}, {"subjects", job->config.subjects}, {"seed", job->config.seed}});
  return {{"id", rec.id}, {"status", "running"}, {"ws", "/ws/experiments/" + std::to_string(rec.id)}};
}

std::vector<std::string> ExperimentManager::greeting(std::int64_t id, const std::string& role) {
  const auto rec = ctx_.store->experiment(id);
  if (rec && rec->status == "running" && rec->owner && *rec->owner != ctx_.server_id)
    throw elsewhere(*ctx_.store, "experiment.elsewhere", "experiment " + std::to_string(id) + " runs on", *rec->owner,
                    "watch it there");  // its progress is published by the server that runs it
  json hello = base_hello(role, "fast");
  hello["experiment_id"] = id;
  hello["status"] = rec ? rec->status : "failed";
  std::vector<std::string> out{wire_text(hello)};
  if (rec) {
    json p = rec->progress;
    p["type"] = "experiment";
    p["experiment_id"] = id;
    p["status"] = rec->status;
    out.push_back(wire_text(p));
  }
  return out;
}

void ExperimentManager::run(const std::shared_ptr<Job>& job) {
  apply_thread_role(ThreadRole::background);
  const std::string channel = "experiment/" + std::to_string(job->id);
  const auto t0 = std::chrono::steady_clock::now();
  auto progress = [&](int done, const std::string& status) {
    const json p = {{"subjects_done", done}, {"subjects", job->config.subjects},
                    {"fraction", static_cast<double>(done) / job->config.subjects}};
    json msg = p;
    msg["type"] = "experiment";
    msg["experiment_id"] = job->id;
    msg["status"] = status;
    ctx_.server->publish(channel, wire_text(msg), net::Priority::reliable);
    try {
      ctx_.store->update_experiment_progress(job->id, p);
    } catch (const std::exception& e) {
      ctx_.log->warning("experiment.progress_not_stored", {{"experiment_id", job->id}, {"error", e.what()}});
    }
  };
  try {
    study::StudyResult result;
    result.config = job->config;
    for (int i = 0; i < job->config.subjects; ++i) {
      if (job->cancel) throw Error("server.shutdown", "the server stopped during the experiment");
      result.subjects.push_back(study::run_subject(job->config, i));
      store_subject(*ctx_.store, job->id, result.subjects.back(), job->config.seed);
      progress(i + 1, "running");
    }
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const json summary = study::summary_json(study::analyse(result.all_trials()), wall_s);
    ctx_.store->finish_experiment(job->id, "done", summary, nullptr);
    progress(job->config.subjects, "done");
    ctx_.log->info("experiment.done", {{"experiment_id", job->id}, {"wall_s", wall_s}});
  } catch (const std::exception& e) {
    const auto* re = dynamic_cast<const Error*>(&e);
    const json error = {{"code", re ? re->code() : std::string("server.internal")}, {"message", e.what()}};
    try {
      ctx_.store->finish_experiment(job->id, "failed", nullptr, error);
    } catch (const std::exception& ex) {
      ctx_.log->error("experiment.not_stored", {{"experiment_id", job->id}, {"error", ex.what()}});
    }
    json msg = {{"type", "experiment"}, {"experiment_id", job->id}, {"status", "failed"}, {"subjects", job->config.subjects},
                {"subjects_done", 0}, {"fraction", 0.0}, {"error", error}};
    ctx_.server->publish(channel, wire_text(msg), net::Priority::reliable);
    ctx_.log->warning("experiment.failed", {{"experiment_id", job->id}, {"error", error}});
  }
  job->done = true;
}

void ExperimentManager::shutdown() {
  std::vector<std::shared_ptr<Job>> jobs;
  {
    std::lock_guard lock(mutex_);
    jobs.swap(jobs_);
  }
  for (auto& j : jobs) j->cancel = true;
  for (auto& j : jobs)
    if (j->thread.joinable()) j->thread.join();
}

}  // namespace reach::service
