#pragma once
// Where a virtual subject looked, read back from the gaze markers its EEG carries (onset of a
// stimulus, gaze on nothing), so that every step can say which stimulus filled most of its
// decoding window and how often the gaze changed in it. Other sources send no gaze markers:
// their windows have gaze −1 and no changes.
#include <cstdint>
#include <deque>
#include <utility>
#include <vector>

#include "reach/eeg/recording.hpp"

namespace reach::task {

struct WindowGaze {
  int stimulus = -1;  // the stimulus looked at for most of the window; -1: nothing, or unknown
  int changes = 0;    // gaze changes inside the window
};

class GazeTrace {
public:
  // The markers of one chunk (any order; stream sample indices); other events are ignored.
  void add(const std::vector<eeg::Event>& events);
  // Samples [end − n, end): the stimulus with the most samples (ties: the later one) and the
  // changes inside. Forgets changes older than end − n, so windows must not move backwards.
  WindowGaze window(std::int64_t end, std::int64_t n);

private:
  std::deque<std::pair<std::int64_t, int>> changes_;  // (first sample, stimulus), by sample
  int before_ = -1;                                    // the gaze before changes_.front()
};

}  // namespace reach::task
