#pragma once
// JSON views of the stored records and live data, exactly as proto/ describes them.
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
nlohmann::json step_json(const db::Step& s);
nlohmann::json event_json(const db::Event& e);
nlohmann::json metrics_json(const task::TrialMetrics& m);

db::Step to_db_step(const task::StepRecord& s, std::int64_t trial_id);
nlohmann::json step_message(const task::StepRecord& s, std::optional<std::int64_t> trial_id);
nlohmann::json state_message(const task::StateFrame& f, task::SessionState state);
nlohmann::json arm_message(const sim::ArmState& a);

// The fields every hello carries (stimulus layout, workspace, board, version); the session and
// calibration channels add their own.
nlohmann::json base_hello(const std::string& role, const std::string& pace);

// CSV of trials' steps (one row a step, the trial's columns first).
std::string trials_csv_header();
std::string trial_csv_rows(const db::Trial& t, const std::vector<db::Step>& steps);

}  // namespace reach::service
