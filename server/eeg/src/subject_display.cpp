// The stimulation screen as the subject sees it: the paper's stimuli, and the luminance a display
// shows at each vsync, dropped frames held.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "reach/core/errors.hpp"
#include "reach/eeg/virtual_subject.hpp"
#include "subject_model.hpp"

namespace reach::eeg {

const std::vector<Stimulus>& paper_stimuli() {
  static const std::vector<Stimulus> s = {
      {"up_high", 7.0, 255.0, 1, true},     {"up_low", 7.0, 180.0, 1, false},
      {"right_high", 8.0, 255.0, 2, true},  {"right_low", 8.0, 180.0, 2, false},
      {"down_high", 9.0, 255.0, 3, true},   {"down_low", 9.0, 180.0, 3, false},
      {"left_high", 12.0, 255.0, 4, true},  {"left_low", 12.0, 180.0, 4, false},
  };
  return s;
}

namespace {

bool vsync_dropped(const DisplayModel& d, std::int64_t k) {
  if (std::binary_search(d.dropped_frames.begin(), d.dropped_frames.end(), k)) return true;
  if (d.drop_probability <= 0.0) return false;
  std::uint64_t h = d.drop_seed ^ (static_cast<std::uint64_t>(k) * 0xD1B54A32D192ED03ull);
  const double u = static_cast<double>(splitmix64(h) >> 11) * 0x1.0p-53;
  return u < d.drop_probability;
}

}  // namespace

void subject_detail::validate_display(const DisplayModel& d) {
  require_within("display.refresh_hz", d.refresh_hz, 1.0, 1000.0);
  require_within("display.assumed_refresh_hz", d.assumed_refresh_hz, 1.0, 1000.0);
  require_within("display.drop_probability", d.drop_probability, 0.0, 0.9);
  require(std::is_sorted(d.dropped_frames.begin(), d.dropped_frames.end()),
          "display.dropped_frames", "an unsorted list", "vsync indices in increasing order");
}

std::int64_t shown_frame(const DisplayModel& display, std::int64_t vsync) {
  std::int64_t k = vsync;
  while (k > 0 && vsync_dropped(display, k)) --k;  // the previous image is held
  return k;
}

double shown_luminance(const DisplayModel& display, const Stimulus& s, std::int64_t vsync) {
  const auto i = static_cast<double>(shown_frame(display, vsync));
  // sin(2π f i / R), the phase reduced exactly first so long runs keep full precision.
  const double cycles = std::fmod(s.freq_hz * i, display.assumed_refresh_hz) / display.assumed_refresh_hz;
  return s.luminance * (1.0 + std::sin(2.0 * std::numbers::pi * cycles)) / 2.0;
}

}  // namespace reach::eeg
