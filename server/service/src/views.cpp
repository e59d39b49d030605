#include "reach/service/views.hpp"

#include "reach/study/tables.hpp"

#include <cmath>
#include <sstream>

#include <Eigen/Geometry>

#include "reach/core/velocity.hpp"
#include "reach/eeg/virtual_subject.hpp"
#include "reach/service/api_util.hpp"
#include "reach/sim/board.hpp"

#ifndef REACH_VERSION
#define REACH_VERSION "0.0.0"
#endif

namespace reach::service {
namespace {
using nlohmann::json;
json xy(const Eigen::Vector2d& v) { return json::array({v.x(), v.y()}); }
json xyz(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }
// JSON has no NaN: a non-finite number is null.
json num(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }
}  // namespace

json subject_json(const db::Subject& s) {
  return {{"id", s.id}, {"code", s.code}, {"notes", s.notes}, {"created_utc", s.created_utc}, {"updated_utc", s.updated_utc}};
}

json token_json(const db::Token& t) {
  return {{"id", t.id}, {"role", t.role}, {"label", t.label}, {"created_utc", t.created_utc}, {"revoked_utc", opt(t.revoked_utc)}};
}

json recording_json(const db::Recording& r) {
  return {{"id", r.id},         {"subject_id", r.subject_id}, {"origin", r.origin},   {"format", r.format},
          {"bytes", r.bytes},   {"sha256", r.sha256_hex},     {"srate_hz", r.srate_hz}, {"n_channels", r.n_channels},
          {"n_samples", r.n_samples}, {"meta", r.meta},       {"created_utc", r.created_utc},
          {"owner", opt(r.owner)}};
}

json calibration_json(const db::Calibration& c) {
  return {{"id", c.id},
          {"subject_id", c.subject_id},
          {"status", c.status},
          {"request", c.request},
          {"progress", c.progress},
          {"report", c.report},
          {"model_id", opt(c.model_id)},
          {"recording_id", opt(c.recording_id)},
          {"error", c.error},
          {"created_utc", c.created_utc},
          {"finished_utc", opt(c.finished_utc)},
          {"owner", opt(c.owner)},
          {"ws", "/ws/calibrations/" + std::to_string(c.id)}};
}

json model_summary_json(const db::Model& m) {
  return {{"id", m.id},         {"subject_id", m.subject_id},            {"version", m.version},
          {"active", m.active}, {"calibration_id", opt(m.calibration_id)}, {"created_utc", m.created_utc}};
}

json model_json(const db::Model& m) {
  json j = model_summary_json(m);
  j["model"] = m.model;
  return j;
}

json trial_json(const db::Trial& t) {
  return {{"id", t.id},
          {"session_id", t.session_id},
          {"subject_id", t.subject_id},
          {"method", t.method},
          {"task", t.task},
          {"index", t.index},
          {"attempt", t.attempt},
          {"status", t.status},
          {"targets", t.targets},
          {"metrics", t.metrics},
          {"start_t_s", t.start_t_s},
          {"end_t_s", opt(t.end_t_s)},
          {"created_utc", t.created_utc}};
}

json step_json(const core::Step& s) {
  return {{"k", s.k},
          {"t", s.t_s},
          {"class", s.cls},
          {"rho", s.rho},
          {"alpha", num(s.alpha)},
          {"d", num(s.d)},
          {"speed", s.speed_px_s},
          {"velocity", json::array({s.vx_px_s, s.vy_px_s})},
          {"cursor", json::array({s.cursor_x_px, s.cursor_y_px})},
          {"target", json::array({s.target_x_px, s.target_y_px})},
          {"robot_tcp", json::array({s.tcp_x_mm, s.tcp_y_mm, s.tcp_z_mm})},
          {"projected", json::array({s.projected_x_mm, s.projected_y_mm})},
          {"tracking_error_mm", s.tracking_error_mm},
          {"gaze", s.gaze},
          {"gaze_changes", s.gaze_changes}};
}

json event_json(const db::Event& e) {
  return {{"id", e.id},       {"session_id", opt(e.session_id)}, {"level", e.level},
          {"kind", e.kind},   {"message", e.message},            {"data", e.data},
          {"created_utc", e.created_utc}};
}

json metrics_json(const task::TrialMetrics& m) {
  return {{"status", m.status},
          {"reaching_time_s", opt(m.reaching_time_s)},
          {"final_distance_px", num(m.final_distance_px)},
          {"last4_distance_px", num(m.last4_distance_px)},
          {"deceleration_success", m.deceleration_success ? json(*m.deceleration_success) : json(nullptr)},
          {"failures", m.failures},
          {"targets_hit", m.targets_hit},
          {"n_steps", m.n_steps},
          {"tracking_error_mean_mm", num(m.tracking_error_mean_mm)},
          {"tracking_error_final_mm", num(m.tracking_error_final_mm)},
          {"tracking_error_mean_norm", num(m.tracking_error_mean_norm)},
          {"tracking_error_final_norm", num(m.tracking_error_final_norm)}};
}

task::TrialMetrics metrics_from_json(const json& j) {
  task::TrialMetrics m;
  if (!j.is_object()) return m;
  const auto real = [&](const char* key, double& out) {
    if (const auto it = j.find(key); it != j.end() && it->is_number()) out = it->get<double>();
  };
  const auto integer = [&](const char* key, int& out) {
    if (const auto it = j.find(key); it != j.end() && it->is_number_integer()) out = it->get<int>();
  };
  if (const auto it = j.find("status"); it != j.end() && it->is_string()) m.status = it->get<std::string>();
  if (const auto it = j.find("reaching_time_s"); it != j.end() && it->is_number()) m.reaching_time_s = it->get<double>();
  if (const auto it = j.find("deceleration_success"); it != j.end() && it->is_boolean())
    m.deceleration_success = it->get<bool>();
  real("final_distance_px", m.final_distance_px);
  real("last4_distance_px", m.last4_distance_px);
  integer("failures", m.failures);
  integer("targets_hit", m.targets_hit);
  integer("n_steps", m.n_steps);
  real("tracking_error_mean_mm", m.tracking_error_mean_mm);
  real("tracking_error_final_mm", m.tracking_error_final_mm);
  real("tracking_error_mean_norm", m.tracking_error_mean_norm);
  real("tracking_error_final_norm", m.tracking_error_final_norm);
  return m;
}

db::Step to_db_step(const core::Step& s, std::int64_t trial_id) {
  db::Step d;
  static_cast<core::Step&>(d) = s;
  d.trial_id = trial_id;
  return d;
}

json step_message(const core::Step& s, std::optional<std::int64_t> trial_id) {
  json j = step_json(s);
  j["type"] = "step";
  j["trial_id"] = opt(trial_id);
  j["trial_index"] = s.trial_index;
  j["attempt"] = s.attempt;
  return j;
}

json state_message(const task::StateFrame& f, task::SessionState state) {
  return {{"type", "state"},
          {"t", f.t_s},
          {"phase", task::to_string(f.phase)},
          {"session_state", task::to_string(state)},
          {"trial_index", f.trial_index},
          {"attempt", f.attempt},
          {"target_index", f.target_index},
          {"n_trials", f.n_trials},
          {"trial_t", f.trial_t_s},
          {"cursor", xy(f.cursor_px)},
          {"target", f.target_px ? xy(*f.target_px) : json(nullptr)},
          {"velocity", xy(f.velocity_px_s)}};
}

json targets_json(const std::vector<Eigen::Vector2d>& targets) {
  json out = json::array();
  for (const auto& t : targets) out.push_back(xy(t));
  return out;
}

json arm_message(const sim::ArmState& a) {
  json q = json::array(), qd = json::array();
  for (int i = 0; i < 6; ++i) {
    q.push_back(a.q_rad[i]);
    qd.push_back(a.qd_radps[i]);
  }
  const Eigen::Quaterniond r(a.tcp_pose.rotation());
  const Eigen::Vector3d p = a.tcp_pose.translation() * 1000.0;
  return {{"type", "arm"},
          {"t", a.t_s},
          {"q", q},
          {"qd", qd},
          {"tcp", {{"position_mm", xyz(p)}, {"quaternion_wxyz", json::array({r.w(), r.x(), r.y(), r.z()})}}},
          {"tcp_speed_mm_s", a.tcp_velocity_mps.norm() * 1000.0},
          {"flags",
           {{"moving", a.flags.moving},
            {"at_boundary", a.flags.at_boundary},
            {"speed_capped", a.flags.speed_capped},
            {"joint_speed_scaled", a.flags.joint_speed_scaled},
            {"watchdog_tripped", a.flags.watchdog_tripped},
            {"near_singularity", a.flags.near_singularity},
            {"at_joint_limit", a.flags.at_joint_limit},
            {"disconnected", a.flags.disconnected}}}};
}

json base_hello(const std::string& role, const std::string& pace) {
  static const char* directions[] = {"up", "right", "down", "left"};
  json stimuli = json::array();
  const auto& st = eeg::paper_stimuli();
  for (std::size_t i = 0; i < st.size(); ++i)
    stimuli.push_back({{"index", i},
                       {"cls", st[i].cls - 1},
                       {"direction", directions[(st[i].cls - 1) & 3]},
                       {"freq_hz", st[i].freq_hz},
                       {"luminance", static_cast<int>(st[i].luminance)}});
  const sim::Board board;
  const core::Workspace ws;
  return {{"type", "hello"},
          {"role", role},
          {"pace", pace},
          {"workspace", {{"width_px", ws.width_px}, {"height_px", ws.height_px}}},
          {"board",
           {{"x_min_m", board.x_min_m},
            {"x_max_m", board.x_max_m},
            {"y_min_m", board.y_min_m},
            {"y_max_m", board.y_max_m},
            {"surface_z_m", board.surface_z_m}}},
          {"stimuli", stimuli},
          {"refresh_hint_hz", 60},
          {"server_version", REACH_VERSION}};
}

namespace {
const std::vector<std::string>& trial_csv_context() {
  static const std::vector<std::string> names = {"trial_id", "session_id", "subject_id", "method", "task",
                                                 "index", "attempt", "status"};
  return names;
}
}  // namespace

std::string trials_csv_header() {
  std::ostringstream o;
  study::write_step_csv_header(o, trial_csv_context());
  return o.str();
}

std::string trial_csv_rows(const db::Trial& t, const std::vector<db::Step>& steps) {
  const std::vector<std::string> context = {std::to_string(t.id), std::to_string(t.session_id),
                                            std::to_string(t.subject_id), t.method, t.task,
                                            std::to_string(t.index), std::to_string(t.attempt), t.status};
  std::ostringstream o;
  for (const auto& s : steps) study::write_step_csv_row(o, context, s);
  return o.str();
}

void ResultsSummary::Mean::add(const json& metrics, const char* key) {
  if (!metrics.is_object()) return;
  const auto it = metrics.find(key);
  if (it == metrics.end() || it->is_null()) return;
  sum += it->is_boolean() ? (it->get<bool>() ? 1.0 : 0.0) : it->get<double>();
  ++n;
}

json ResultsSummary::Mean::value() const { return n ? json(sum / n) : json(nullptr); }

void ResultsSummary::add(const db::Trial& t) {
  const bool hit = t.status == "hit";
  if (!hit && t.status != "failed") return;
  Group& g = groups_[{t.method, t.task}];
  ++g.n_trials;
  g.hits += hit;
  g.failures += !hit;
  if (hit) {
    // A failed trial has no reaching time.
    g.reaching_time_s.add(t.metrics, "reaching_time_s");
    g.deceleration_success.add(t.metrics, "deceleration_success");
  }
  g.final_distance_px.add(t.metrics, "final_distance_px");
  g.last4_distance_px.add(t.metrics, "last4_distance_px");
  g.tracking_error_mean_mm.add(t.metrics, "tracking_error_mean_mm");
}

json ResultsSummary::methods() const {
  json methods = json::object();
  for (const char* m : {"proposed", "dav", "dv"}) {
    json per_task = json::object();
    for (const char* tk : {"single", "multi"}) {
      const auto it = groups_.find({m, tk});
      const Group g = it == groups_.end() ? Group{} : it->second;
      per_task[tk] = {{"n_trials", g.n_trials},
                      {"n_hits", g.hits},
                      {"reaching_time_s", g.reaching_time_s.value()},
                      {"final_distance_px", g.final_distance_px.value()},
                      {"last4_distance_px", g.last4_distance_px.value()},
                      {"deceleration_success", g.deceleration_success.value()},
                      {"failures", g.failures},
                      {"tracking_error_mean_mm", g.tracking_error_mean_mm.value()}};
    }
    methods[m] = per_task;
  }
  return methods;
}

}  // namespace reach::service
