// The pure parts of the task module: names, validation, target drawing and trial metrics.
#include <algorithm>
#include <cmath>

#include "reach/core/errors.hpp"
#include "reach/core/gmm.hpp"
#include "reach/task/session.hpp"

namespace reach::task {

const char* to_string(TaskKind kind) { return kind == TaskKind::single ? "single" : "multi"; }

TaskKind task_kind_from(const std::string& name) {
  if (name == "single") return TaskKind::single;
  if (name == "multi") return TaskKind::multi;
  throw InvalidArgument("task", "'" + name + "'", "single, multi");
}

core::ControlMethod method_from(const std::string& name) {
  if (name == "proposed") return core::ControlMethod::proposed;
  if (name == "dav") return core::ControlMethod::dav;
  if (name == "dv") return core::ControlMethod::dv;
  throw InvalidArgument("method", "'" + name + "'", "proposed, dav, dv");
}

const char* to_string(core::ControlMethod method) {
  switch (method) {
    case core::ControlMethod::proposed: return "proposed";
    case core::ControlMethod::dav: return "dav";
    case core::ControlMethod::dv: return "dv";
  }
  return "?";
}

const char* to_string(SessionState state) {
  switch (state) {
    case SessionState::created: return "created";
    case SessionState::running: return "running";
    case SessionState::paused: return "paused";
    case SessionState::stopped: return "stopped";
    case SessionState::finished: return "finished";
    case SessionState::failed: return "failed";
  }
  return "?";
}

const char* to_string(Phase phase) {
  switch (phase) {
    case Phase::lead_in: return "lead_in";
    case Phase::rest: return "rest";
    case Phase::moving: return "moving";
    case Phase::done: return "done";
  }
  return "?";
}

namespace {
void finite_positive(const char* name, double v) {
  if (!(v > 0.0 && std::isfinite(v))) throw InvalidArgument(name, detail::to_text(v), "a finite value > 0");
}
void finite_non_negative(const char* name, double v) {
  if (!(v >= 0.0 && std::isfinite(v))) throw InvalidArgument(name, detail::to_text(v), "a finite value >= 0");
}
}  // namespace

void TaskParams::validate() const {
  require_within("step_s", step_s, 0.05, 10.0);
  finite_positive("hit_radius_px", hit_radius_px);
  require_within("hit_steps", hit_steps, 1, 1000);
  finite_positive("single_timeout_s", single_timeout_s);
  finite_positive("multi_timeout_s", multi_timeout_s);
  require_within("targets_per_multi_trial", targets_per_multi_trial, 1, 100);
  require_within("max_attempts", max_attempts, 1, 100);
  finite_non_negative("target_radius_px", target_radius_px);
  finite_non_negative("cursor_radius_px", cursor_radius_px);
  finite_non_negative("rest_s", rest_s);
  finite_positive("arm_settle_mm", arm_settle_mm);
  finite_positive("max_rest_s", max_rest_s);
  require(max_rest_s >= rest_s, "max_rest_s", detail::to_text(max_rest_s), ">= rest_s (" + detail::to_text(rest_s) + ")");
}

void SessionConfig::validate() const {
  task.validate();
  finite_positive("workspace.width_px", workspace.width_px);
  finite_positive("workspace.height_px", workspace.height_px);
  board.validate();
  require_within("state_rate_hz", state_rate_hz, 0.1, 1000.0);
  require_within("tick_s", tick_s, 1e-4, task.step_s);
  finite_positive("stall_s", stall_s);
  require_within("lead_in_s", lead_in_s, 0.0, 60.0);
  require_within("arm_accel_mps2", arm_accel_mps2, 1e-3, 20.0);
  finite_positive("rest_gain_per_s", rest_gain_per_s);
  require_within("rest_speed_mps", rest_speed_mps, 1e-4, 1.0);
  for (std::size_t i = 0; i < trials.size(); ++i) {
    const std::string name = "trials[" + std::to_string(i) + "]";
    if (trials[i].empty()) throw InvalidArgument(name, "no targets", "at least one target");
    if (task.kind == TaskKind::single && trials[i].size() != 1)
      throw InvalidArgument(name, std::to_string(trials[i].size()) + " targets", "one target (single task)");
    for (std::size_t k = 0; k < trials[i].size(); ++k) {
      const auto& p = trials[i][k];
      if (!(p.allFinite() && p.x() >= 0 && p.x() <= workspace.width_px && p.y() >= 0 && p.y() <= workspace.height_px))
        throw InvalidArgument(name + "[" + std::to_string(k) + "]",
                              detail::to_text(p.x()) + ", " + detail::to_text(p.y()), "inside the workspace");
    }
  }
}

std::vector<int> shown_stimuli(core::ControlMethod method) {
  if (shows_dim_stimuli(method)) return {0, 1, 2, 3, 4, 5, 6, 7};
  return {eeg::kUpHigh, eeg::kRightHigh, eeg::kDownHigh, eeg::kLeftHigh};
}

bool shows_dim_stimuli(core::ControlMethod method) { return method == core::ControlMethod::proposed; }

eeg::TaskGaze::Params task_gaze_params(const eeg::SubjectParams& subject, core::ControlMethod method,
                                       eeg::GazePath path, const TaskParams& task) {
  eeg::TaskGaze::Params p = eeg::TaskGaze::from(subject);
  p.path = path;
  p.axis_tolerance_px = task.hit_radius_px / std::sqrt(2.0);
  p.dim_stimuli = shows_dim_stimuli(method);
  return p;
}

std::vector<std::vector<Eigen::Vector2d>> draw_targets(const TaskParams& task, int n_trials, std::uint64_t seed,
                                                       const core::Workspace& workspace) {
  require_within("n_trials", n_trials, 1, 10000);
  const double r = task.target_radius_px;
  require(workspace.width_px > 2 * r && workspace.height_px > 2 * r, "target_radius_px", detail::to_text(r),
          "less than half the workspace's smaller side");
  const int per_trial = task.kind == TaskKind::single ? 1 : task.targets_per_multi_trial;
  core::PortableRng rng(seed);
  std::vector<std::vector<Eigen::Vector2d>> trials(static_cast<std::size_t>(n_trials));
  for (auto& t : trials)
    for (int k = 0; k < per_trial; ++k) {
      const double x = r + rng.uniform() * (workspace.width_px - 2 * r);
      const double y = r + rng.uniform() * (workspace.height_px - 2 * r);
      t.emplace_back(x, y);
    }
  return trials;
}

TrialMetrics compute_metrics(const std::vector<core::Step>& steps, const std::string& status, double v_cons_px_s,
                             double board_diagonal_mm, int failures) {
  TrialMetrics m;
  m.status = status;
  m.failures = failures;
  m.n_steps = static_cast<int>(steps.size());
  if (steps.empty()) return m;
  const core::Step& last = steps.back();
  if (status == "hit") m.reaching_time_s = last.t_s;
  // Distances to the target of the last step (multi: the last target that was current).
  const Eigen::Vector2d target = last.target_px();
  auto distance = [&](const core::Step& s) { return (s.cursor_px() - target).norm(); };
  m.final_distance_px = distance(last);
  const std::size_t n4 = std::min<std::size_t>(4, steps.size());
  double sum = 0.0;
  for (std::size_t i = steps.size() - n4; i < steps.size(); ++i) sum += distance(steps[i]);
  m.last4_distance_px = sum / static_cast<double>(n4);
  // Every method gets it; DAV and DV move at v_cons itself, so they never pass (strict <).
  if (steps.size() >= 4) {
    bool all_below = true;
    for (std::size_t i = steps.size() - 4; i < steps.size(); ++i) all_below = all_below && steps[i].speed_px_s < v_cons_px_s;
    m.deceleration_success = all_below;
  }
  // Targets hit: every change of target was a hit, and a "hit" trial hit its last one.
  int changes = 0;
  for (std::size_t i = 1; i < steps.size(); ++i)
    if (steps[i].target_px() != steps[i - 1].target_px()) ++changes;
  m.targets_hit = changes + (status == "hit" ? 1 : 0);
  double te = 0.0;
  for (const auto& s : steps) te += s.tracking_error_mm;
  m.tracking_error_mean_mm = te / static_cast<double>(steps.size());
  m.tracking_error_final_mm = last.tracking_error_mm;
  if (board_diagonal_mm > 0) {
    m.tracking_error_mean_norm = m.tracking_error_mean_mm / board_diagonal_mm;
    m.tracking_error_final_norm = m.tracking_error_final_mm / board_diagonal_mm;
  }
  return m;
}

}  // namespace reach::task
