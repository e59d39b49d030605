#include "reach/task/gaze_trace.hpp"

#include <algorithm>
#include <map>

#include "reach/eeg/virtual_subject.hpp"

namespace reach::task {

void GazeTrace::add(const std::vector<eeg::Event>& events) {
  for (const auto& e : events) {
    int stimulus = 0;
    if (e.code == eeg::kGazeNoneEvent) stimulus = eeg::kNoGaze;
    else if (e.code >= eeg::kGazeEventBase && e.code < eeg::kGazeEventBase + 0xFF) stimulus = e.code - eeg::kGazeEventBase;
    else continue;
    auto at = std::upper_bound(changes_.begin(), changes_.end(), e.sample,
                               [](std::int64_t s, const auto& c) { return s < c.first; });
    changes_.insert(at, {e.sample, stimulus});
  }
}

WindowGaze GazeTrace::window(std::int64_t end, std::int64_t n) {
  const std::int64_t start = end - n;
  // Changes at or before the window's start only set the gaze it starts with.
  while (!changes_.empty() && changes_.front().first <= start) {
    before_ = changes_.front().second;
    changes_.pop_front();
  }
  WindowGaze w;
  std::map<int, std::int64_t> samples;  // stimulus → samples in the window
  std::map<int, std::int64_t> last_seen;
  int current = before_;
  std::int64_t from = start;
  for (const auto& [sample, stimulus] : changes_) {
    if (sample >= end) break;
    samples[current] += sample - from;
    last_seen[current] = sample;
    if (stimulus != current) ++w.changes;
    current = stimulus;
    from = sample;
  }
  samples[current] += end - from;
  last_seen[current] = end;
  std::int64_t best = -1;
  for (const auto& [stimulus, count] : samples)
    if (count > best || (count == best && last_seen[stimulus] > last_seen[w.stimulus])) {
      best = count;
      w.stimulus = stimulus;
    }
  return w;
}

}  // namespace reach::task
