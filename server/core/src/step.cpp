#include "reach/core/step.hpp"

namespace reach::core {

const std::vector<StepField>& step_fields() {
  static const std::vector<StepField> fields = {
      {"t_s", nullptr, &Step::t_s},
      {"class", &Step::cls, nullptr},
      {"rho", nullptr, nullptr, &Step::rho, 4},
      {"alpha", nullptr, &Step::alpha},
      {"d", nullptr, &Step::d},
      {"speed_px_s", nullptr, &Step::speed_px_s},
      {"vx_px_s", nullptr, &Step::vx_px_s},
      {"vy_px_s", nullptr, &Step::vy_px_s},
      {"cursor_x_px", nullptr, &Step::cursor_x_px},
      {"cursor_y_px", nullptr, &Step::cursor_y_px},
      {"target_x_px", nullptr, &Step::target_x_px},
      {"target_y_px", nullptr, &Step::target_y_px},
      {"tcp_x_mm", nullptr, &Step::tcp_x_mm},
      {"tcp_y_mm", nullptr, &Step::tcp_y_mm},
      {"tcp_z_mm", nullptr, &Step::tcp_z_mm},
      {"projected_x_mm", nullptr, &Step::projected_x_mm},
      {"projected_y_mm", nullptr, &Step::projected_y_mm},
      {"tracking_error_mm", nullptr, &Step::tracking_error_mm},
      {"gaze", &Step::gaze, nullptr},
      {"gaze_changes", &Step::gaze_changes, nullptr},
  };
  return fields;
}

}  // namespace reach::core
