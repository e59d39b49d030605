#include "reach/eeg/recording.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "reach/core/errors.hpp"

namespace reach::eeg {

void require_finite(const Recording& rec) {
  if (rec.data.allFinite()) return;
  Eigen::Index first_c = -1, first_s = -1, count = 0;
  for (Eigen::Index s = 0; s < rec.data.cols(); ++s)
    for (Eigen::Index c = 0; c < rec.data.rows(); ++c)
      if (!std::isfinite(rec.data(c, s))) {
        if (count == 0) {
          first_c = c;
          first_s = s;
        }
        ++count;
      }
  const auto c = static_cast<std::size_t>(first_c);
  const std::string channel = c < rec.channel_names.size() ? rec.channel_names[c] : "";
  throw DataError("non_finite",
                  rec.source.string() + ": expected finite samples, found " +
                      std::to_string(count) + " NaN/infinite value(s); the first at channel " +
                      std::to_string(first_c) + (channel.empty() ? "" : " (" + channel + ")") +
                      ", sample " + std::to_string(first_s));
}

void sort_events(Recording& rec) {
  std::stable_sort(rec.events.begin(), rec.events.end(),
                   [](const Event& a, const Event& b) { return a.sample < b.sample; });
}

}  // namespace reach::eeg
