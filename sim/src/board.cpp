#include <cmath>
#include <string>

#include "reach/core/errors.hpp"
#include "reach/sim/board.hpp"

namespace reach::sim {

double Board::diagonal_m() const { return std::hypot(depth_m(), width_m()); }

void Board::validate() const {
  require(std::isfinite(x_min_m) && std::isfinite(x_max_m) && x_min_m < x_max_m, "board.x_min_m/x_max_m",
          detail::to_text(x_min_m) + ".." + detail::to_text(x_max_m), "finite, x_min_m < x_max_m");
  require(std::isfinite(y_min_m) && std::isfinite(y_max_m) && y_min_m < y_max_m, "board.y_min_m/y_max_m",
          detail::to_text(y_min_m) + ".." + detail::to_text(y_max_m), "finite, y_min_m < y_max_m");
  require_within("board.surface_z_m", surface_z_m, -1.0, 1.0);
  require_positive("board.thickness_m", thickness_m);
}

CursorToBoard::CursorToBoard(const Board& board, const CursorWorkspace& cursor) : board_(board), cursor_(cursor) {
  board_.validate();
  require_positive("cursor.width_px", cursor_.width_px);
  require_positive("cursor.height_px", cursor_.height_px);
}

Eigen::Vector2d CursorToBoard::position_m(const Eigen::Vector2d& cursor_px) const {
  const Eigen::Vector2d c = board_.centre_m();
  return {c.x() - board_.depth_m() * (cursor_px.y() - cursor_.height_px / 2) / cursor_.height_px,
          c.y() - board_.width_m() * (cursor_px.x() - cursor_.width_px / 2) / cursor_.width_px};
}

Eigen::Vector2d CursorToBoard::velocity_mps(const Eigen::Vector2d& cursor_pxps) const {
  return {-board_.depth_m() * cursor_pxps.y() / cursor_.height_px,
          -board_.width_m() * cursor_pxps.x() / cursor_.width_px};
}

TrackingError CursorToBoard::tracking_error(const Eigen::Vector2d& cursor_px, const Eigen::Vector2d& tcp_xy_m) const {
  const double d = (position_m(cursor_px) - tcp_xy_m).norm();
  return {d * 1000.0, d / board_.diagonal_m()};
}

}  // namespace reach::sim
