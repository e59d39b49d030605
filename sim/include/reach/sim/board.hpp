#pragma once
// The whiteboard in the UR Base frame (its placement in the UR5 fact sheet) and the cursor ->
// board mapping of the paper's eq. 12: robot x from screen y, robot y from screen x, both negated.
#include <Eigen/Core>

namespace reach::sim {

struct Board {
  // Lying flat, long (803 mm) side across the robot, centred on its forward axis.
  double x_min_m = -0.710, x_max_m = -0.240;
  double y_min_m = -0.4015, y_max_m = 0.4015;
  double surface_z_m = 0.0;   // board surface height in the base frame
  double thickness_m = 0.02;  // the static box below the surface

  Eigen::Vector2d centre_m() const { return {(x_min_m + x_max_m) / 2, (y_min_m + y_max_m) / 2}; }
  double depth_m() const { return x_max_m - x_min_m; }   // W_h: 470 mm
  double width_m() const { return y_max_m - y_min_m; }   // W_w: 803 mm
  double diagonal_m() const;
  // Throws reach::InvalidArgument naming the field when the rectangle is empty or not finite.
  void validate() const;
};

// Cursor workspace in pixels, screen axes (x right, y down), origin top-left.
struct CursorWorkspace {
  double width_px = 1060.0;   // w_w
  double height_px = 620.0;   // w_h
};

struct TrackingError {
  double mm = 0.0;
  double normalised = 0.0;  // by the board diagonal
};

class CursorToBoard {
public:
  CursorToBoard(const Board& board = {}, const CursorWorkspace& cursor = {});
  // Board point (base frame x, y in m) the cursor position projects to.
  Eigen::Vector2d position_m(const Eigen::Vector2d& cursor_px) const;
  // eq. 12: v_ax = -W_h v_cy / w_h, v_ay = -W_w v_cx / w_w.
  Eigen::Vector2d velocity_mps(const Eigen::Vector2d& cursor_pxps) const;
  TrackingError tracking_error(const Eigen::Vector2d& cursor_px, const Eigen::Vector2d& tcp_xy_m) const;
  const Board& board() const { return board_; }
  const CursorWorkspace& cursor() const { return cursor_; }

private:
  Board board_;
  CursorWorkspace cursor_;
};

}  // namespace reach::sim
