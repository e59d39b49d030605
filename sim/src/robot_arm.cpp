#include "reach/sim/robot_arm.hpp"

#include <cmath>

#include "reach/core/errors.hpp"

namespace reach::sim {

void check_speedl_arguments(const Eigen::Vector3d& v_base_mps, double accel_mps2, double duration_s) {
  require(v_base_mps.allFinite(), "v_base_mps",
          detail::to_text(v_base_mps.x()) + "," + detail::to_text(v_base_mps.y()) + "," +
              detail::to_text(v_base_mps.z()),
          "finite m/s");
  require(std::abs(v_base_mps.z()) <= 1e-12, "v_base_mps[2]", detail::to_text(v_base_mps.z()),
          "0 (the pen is held at a constant height over the board)");
  require_within("accel_mps2", accel_mps2, kMinToolAccel_mps2, kMaxToolAccel_mps2);
  require_within("duration_s", duration_s, 0.0, kMaxDuration_s);
}

}  // namespace reach::sim
