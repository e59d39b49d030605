#pragma once
// One 0.5 s decision of an online session, as the loop records it, the store keeps it, the
// study's tables and every CSV hold it: what the decoder saw, what the velocity law made of it,
// where the cursor and the arm went, and (virtual sources) where the subject looked. Rows that
// add context (a trial id, a subject and method) derive from it.
#include <vector>

#include <Eigen/Core>

namespace reach::core {

struct Step {
  int trial_index = 0, attempt = 0;  // the trial's (context; the store keeps them on the trial)
  int k = 0;                         // 0-based step index within the trial
  double t_s = 0.0;                  // trial time at the end of the step
  int cls = -1;                      // predicted class 0..3 (0 up, 1 right, 2 down, 3 left); -1 skipped
  std::vector<double> rho;           // (4) canonical correlations; empty when skipped
  double alpha = 0.0;                // PSD at the predicted frequency
  double d = 0.0;                    // posterior difference, [-1, 1]
  double speed_px_s = 0.0;
  double vx_px_s = 0.0, vy_px_s = 0.0;
  double cursor_x_px = 0.0, cursor_y_px = 0.0;  // after the step's move
  double target_x_px = 0.0, target_y_px = 0.0;
  double tcp_x_mm = 0.0, tcp_y_mm = 0.0, tcp_z_mm = 0.0;  // robot base frame
  double projected_x_mm = 0.0, projected_y_mm = 0.0;     // the cursor mapped to the board
  double tracking_error_mm = 0.0;
  // A virtual subject's ground truth over the step's decoding window: the stimulus it looked at
  // for most of the window (-1: none, or not a virtual source) and how often its gaze changed
  // (saccades to nothing and back count).
  int gaze = -1;
  int gaze_changes = 0;
  double decode_latency_s = 0.0;     // wall time of the decision (for /metrics); never stored

  Eigen::Vector2d velocity_px_s() const { return {vx_px_s, vy_px_s}; }
  Eigen::Vector2d cursor_px() const { return {cursor_x_px, cursor_y_px}; }
  Eigen::Vector2d target_px() const { return {target_x_px, target_y_px}; }
  Eigen::Vector3d tcp_mm() const { return {tcp_x_mm, tcp_y_mm, tcp_z_mm}; }
  Eigen::Vector2d projected_mm() const { return {projected_x_mm, projected_y_mm}; }
};

// The stored and tabulated columns of a step after k, in the one order every table uses: the
// store's columns, the CSV files' columns. Exactly one member pointer is set; `values` (rho)
// is one JSON column in the store and n_values CSV columns name_0, name_1, ...
struct StepField {
  const char* name;
  int Step::*integer = nullptr;
  double Step::*real = nullptr;
  std::vector<double> Step::*values = nullptr;
  int n_values = 0;
};
const std::vector<StepField>& step_fields();

}  // namespace reach::core
