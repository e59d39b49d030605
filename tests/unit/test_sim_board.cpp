// The cursor -> board mapping (eq. 12) and the tracking error.
#include <gtest/gtest.h>

#include "reach/core/errors.hpp"
#include "reach/sim/board.hpp"

namespace rs = reach::sim;

TEST(SimBoard, PaperBoard_Is803By470mmAtTheFactSheetPlacement) {
  const rs::Board b;
  EXPECT_NEAR(b.width_m(), 0.803, 1e-12);
  EXPECT_NEAR(b.depth_m(), 0.470, 1e-12);
  EXPECT_NEAR(b.diagonal_m(), std::hypot(0.803, 0.470), 1e-12);
  EXPECT_NEAR(b.centre_m().x(), -0.475, 1e-12);
}

TEST(SimBoard, CursorCentre_ProjectsToTheBoardCentreAndCornersToCorners) {
  const rs::CursorToBoard m;
  EXPECT_LT((m.position_m({530, 310}) - Eigen::Vector2d(-0.475, 0)).norm(), 1e-12);
  // Screen top (y = 0) is the robot's near edge; screen left (x = 0) is +y.
  EXPECT_LT((m.position_m({0, 0}) - Eigen::Vector2d(-0.240, 0.4015)).norm(), 1e-12);
  EXPECT_LT((m.position_m({1060, 620}) - Eigen::Vector2d(-0.710, -0.4015)).norm(), 1e-12);
}

TEST(SimBoard, CursorVelocity_FollowsEquation12) {
  const rs::CursorToBoard m;
  const Eigen::Vector2d v = m.velocity_mps({27, -18});
  EXPECT_NEAR(v.x(), -0.470 * -18 / 620, 1e-15);  // v_ax = -W_h v_cy / w_h
  EXPECT_NEAR(v.y(), -0.803 * 27 / 1060, 1e-15);  // v_ay = -W_w v_cx / w_w
}

TEST(SimBoard, TrackingError_IsInMillimetresAndNormalisedByTheDiagonal) {
  const rs::CursorToBoard m;
  const rs::TrackingError e = m.tracking_error({530, 310}, Eigen::Vector2d(-0.475 + 0.003, 0.004));
  EXPECT_NEAR(e.mm, 5.0, 1e-9);
  EXPECT_NEAR(e.normalised, 0.005 / std::hypot(0.803, 0.470), 1e-12);
}

TEST(SimBoard, EmptyRectangle_IsRejectedNamingTheField) {
  rs::Board b;
  b.x_max_m = b.x_min_m;
  try {
    rs::CursorToBoard m(b);
    FAIL();
  } catch (const reach::InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("board.x_min_m"), std::string::npos);
  }
}
