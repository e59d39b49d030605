#pragma once
// JSON views of the stored records and live data, exactly as proto/ describes them.
#include <map>
#include <string>
#include <utility>

#include <nlohmann/json.hpp>

#include "reach/db/store.hpp"
#include "reach/sim/robot_arm.hpp"
#include "reach/task/session.hpp"

namespace reach::service {

nlohmann::json subject_json(const db::Subject& s);
nlohmann::json token_json(const db::Token& t);
nlohmann::json recording_json(const db::Recording& r);
nlohmann::json calibration_json(const db::Calibration& c);
nlohmann::json model_summary_json(const db::Model& m);
nlohmann::json model_json(const db::Model& m);  // with "model"
nlohmann::json trial_json(const db::Trial& t);
nlohmann::json step_json(const core::Step& s);
nlohmann::json event_json(const db::Event& e);
nlohmann::json metrics_json(const task::TrialMetrics& m);
// The inverse, for metrics read back from the store: a missing or mistyped member keeps its
// default (an absent reaching time or deceleration stays empty).
task::TrialMetrics metrics_from_json(const nlohmann::json& j);

db::Step to_db_step(const core::Step& s, std::int64_t trial_id);
nlohmann::json step_message(const core::Step& s, std::optional<std::int64_t> trial_id);
nlohmann::json state_message(const task::StateFrame& f, task::SessionState state);
nlohmann::json arm_message(const sim::ArmState& a);
nlohmann::json targets_json(const std::vector<Eigen::Vector2d>& targets);  // [[x, y], ...]

// The fields every hello carries (stimulus layout, workspace, board, version); the session and
// calibration channels add their own.
nlohmann::json base_hello(const std::string& role, const std::string& pace);

// GET /results/summary's "methods": trials are added a page at a time and only running sums
// are kept, so a request's memory does not grow with the store (holding every ended trial did,
// and glibc kept each new peak: the RSS trend of the 30-minute soak).
class ResultsSummary {
public:
  void add(const db::Trial& t);  // counts only ended trials (hit, failed)
  nlohmann::json methods() const;  // method → task → n_trials, n_hits, means (null when none)

private:
  struct Mean {
    double sum = 0;
    int n = 0;
    void add(const nlohmann::json& metrics, const char* key);  // a missing or null value is skipped
    nlohmann::json value() const;
  };
  struct Group {
    int n_trials = 0, hits = 0, failures = 0;
    Mean reaching_time_s, deceleration_success;                          // over hits
    Mean final_distance_px, last4_distance_px, tracking_error_mean_mm;  // over hits and failures
  };
  std::map<std::pair<std::string, std::string>, Group> groups_;  // (method, task)
};

// CSV of trials' steps (one row a step, the trial's columns first; study::write_step_csv_row).
std::string trials_csv_header();
std::string trial_csv_rows(const db::Trial& t, const std::vector<db::Step>& steps);

}  // namespace reach::service
