#pragma once
// POST /api/v1/experiments: the paper's study on a virtual cohort, run by the
// server in the background (one subject after another at background priority), with progress
// on the WebSocket channel "experiment/<id>". Its subjects, sessions, trials and steps are
// stored like any others (sessions carry config.experiment_id), so the results pages and
// GET /results/summary show them; the analysis summary (reach experiment --json) is kept on
// the experiment.
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "reach/service/context.hpp"

namespace reach::service {

class ExperimentManager {
public:
  explicit ExperimentManager(ServiceContext& ctx);
  ~ExperimentManager();
  nlohmann::json create(const nlohmann::json& body);  // → 202 {id, status, ws}
  nlohmann::json get(std::int64_t id);
  std::vector<std::string> greeting(std::int64_t id, const std::string& role);
  bool exists(std::int64_t id);
  int running();
  void shutdown();  // stops between subjects; the experiment ends failed (server.shutdown)

private:
  struct Job;
  void run(const std::shared_ptr<Job>& job);
  ServiceContext& ctx_;
  std::mutex mutex_;
  std::vector<std::shared_ptr<Job>> jobs_;
};

nlohmann::json experiment_json(const db::Experiment& e);

}  // namespace reach::service
