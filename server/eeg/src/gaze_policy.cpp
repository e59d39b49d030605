// The gaze policies: where the virtual subject looks, scripted, set from outside or following
// the task's instructions.
#include <cmath>

#include "reach/core/errors.hpp"
#include "reach/eeg/virtual_subject.hpp"

namespace reach::eeg {

using reach::detail::to_text;

ScriptedGaze::ScriptedGaze(std::vector<Segment> schedule, int n_stimuli) : schedule_(std::move(schedule)) {
  for (std::size_t i = 0; i < schedule_.size(); ++i) {
    const auto& s = schedule_[i];
    require(std::isfinite(s.start_s), "schedule[" + std::to_string(i) + "].start_s", to_text(s.start_s),
            "a finite time");
    require(i == 0 || s.start_s > schedule_[i - 1].start_s, "schedule[" + std::to_string(i) + "].start_s",
            to_text(s.start_s), "strictly after the previous segment's start");
    require(s.stimulus == kNoGaze || (s.stimulus >= 0 && s.stimulus < n_stimuli),
            "schedule[" + std::to_string(i) + "].stimulus", std::to_string(s.stimulus),
            "kNoGaze (-1) or 0.." + std::to_string(n_stimuli - 1));
  }
}

int ScriptedGaze::gaze(double t_s) {
  while (next_ < schedule_.size() && schedule_[next_].start_s <= t_s) current_ = schedule_[next_++].stimulus;
  return current_;
}

void ExternalGaze::set(int stimulus) {
  require(stimulus == kNoGaze || (stimulus >= 0 && stimulus < n_stimuli_), "stimulus",
          std::to_string(stimulus), "kNoGaze (-1) or 0.." + std::to_string(n_stimuli_ - 1));
  current_.store(stimulus, std::memory_order_release);
}

const char* to_string(GazePath path) { return path == GazePath::axis_runs ? "axis_runs" : "larger_error"; }

GazePath gaze_path_from_string(const std::string& name) {
  if (name == "axis_runs") return GazePath::axis_runs;
  if (name == "larger_error") return GazePath::larger_error;
  throw InvalidArgument("gaze_path", "'" + name + "'", "axis_runs | larger_error");
}

TaskGaze::TaskGaze(Params params) : params_(params) {
  require_within("reaction_time_s", params.reaction_time_s, 0.0, 10.0);
  require_within("gaze_switch_s", params.gaze_switch_s, 0.0, 10.0);
  require_within("near_threshold_px", params.near_threshold_px, 0.0, 10000.0);
  require_within("axis_tolerance_px", params.axis_tolerance_px, 0.0, 10000.0);
}

TaskGaze::Params TaskGaze::from(const SubjectParams& p) {
  Params out;
  out.reaction_time_s = p.reaction_time_s;
  out.gaze_switch_s = p.gaze_switch_s;
  out.near_threshold_px = p.near_threshold_px;
  return out;
}

namespace {
// The stimulus of a direction: classes 1 up, 2 right, 3 down, 4 left; the dim one when near.
int stimulus_of(bool horizontal, double dx, double dy, bool near) {
  const int cls = horizontal ? (dx >= 0 ? 2 : 4) : (dy > 0 ? 3 : 1);  // y down: dy > 0 is below
  return 2 * (cls - 1) + (near ? 1 : 0);
}
}  // namespace

int TaskGaze::choose(ScreenPoint cursor, ScreenPoint target, double near_threshold_px, bool dim_stimuli) {
  const double dx = target.x_px - cursor.x_px;
  const double dy = target.y_px - cursor.y_px;
  const bool near = dim_stimuli && std::hypot(dx, dy) < near_threshold_px;
  return stimulus_of(std::abs(dx) >= std::abs(dy), dx, dy, near);
}

int TaskGaze::decide() {
  if (params_.path == GazePath::larger_error)
    return choose(cursor_, target_, params_.near_threshold_px, params_.dim_stimuli);
  const double dx = target_.x_px - cursor_.x_px, dy = target_.y_px - cursor_.y_px;
  const double tol = params_.axis_tolerance_px;
  const bool new_target = !in_run_ || target_.x_px != run_target_.x_px || target_.y_px != run_target_.y_px;
  if (new_target) {
    run_horizontal_ = std::abs(dx) >= std::abs(dy);
    run_target_ = target_;
    in_run_ = true;
  }
  const double along = run_horizontal_ ? std::abs(dx) : std::abs(dy);
  const double across = run_horizontal_ ? std::abs(dy) : std::abs(dx);
  // This run is done: turn to the other axis if it still has an error; with both done (the
  // cursor on the target) the eyes stay where they are.
  if (along <= tol && across > tol) run_horizontal_ = !run_horizontal_;
  const bool near = params_.dim_stimuli && std::hypot(dx, dy) < params_.near_threshold_px;
  return stimulus_of(run_horizontal_, dx, dy, near);
}

void TaskGaze::set_task(ScreenPoint cursor, ScreenPoint target) {
  require(std::isfinite(cursor.x_px) && std::isfinite(cursor.y_px), "cursor",
          to_text(cursor.x_px) + ", " + to_text(cursor.y_px), "finite pixel coordinates");
  require(std::isfinite(target.x_px) && std::isfinite(target.y_px), "target",
          to_text(target.x_px) + ", " + to_text(target.y_px), "finite pixel coordinates");
  std::lock_guard lock(mutex_);
  has_task_ = true;
  cursor_ = cursor;
  target_ = target;
  version_.fetch_add(1, std::memory_order_release);
}

void TaskGaze::clear_task() {
  std::lock_guard lock(mutex_);
  has_task_ = false;
  in_run_ = false;
  version_.fetch_add(1, std::memory_order_release);
}

int TaskGaze::gaze(double t_s) {
  // The lock is taken only when the task changed since the last call.
  if (const auto v = version_.load(std::memory_order_acquire); v != seen_version_) {
    std::lock_guard lock(mutex_);
    seen_version_ = version_.load(std::memory_order_relaxed);
    desired_ = has_task_ ? decide() : kNoGaze;
    const int heading = planned_ ? next_ : current_;
    if (desired_ != heading) {
      if (desired_ == current_) {
        planned_ = false;  // changed its mind before moving the eyes
      } else {
        next_ = desired_;
        if (!planned_) move_at_s_ = t_s + params_.reaction_time_s;
        planned_ = true;
      }
    }
  }
  if (planned_ && t_s >= move_at_s_) {
    if (t_s < move_at_s_ + params_.gaze_switch_s) return kNoGaze;  // in the saccade
    current_ = next_;
    planned_ = false;
  }
  return current_;
}

}  // namespace reach::eeg
