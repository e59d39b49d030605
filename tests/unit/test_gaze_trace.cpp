// The gaze of a virtual subject per decoding window, from its markers.
#include <gtest/gtest.h>

#include "reach/eeg/virtual_subject.hpp"
#include "reach/task/gaze_trace.hpp"

namespace {

using reach::eeg::Event;
using reach::eeg::kGazeEventBase;
using reach::eeg::kGazeNoneEvent;
using reach::task::GazeTrace;

Event on(std::int64_t sample, int stimulus) { return {sample, kGazeEventBase + stimulus, 0, ""}; }
Event off(std::int64_t sample) { return {sample, kGazeNoneEvent, 0, ""}; }

TEST(GazeTrace, NoMarkers_IsNoGazeAndNoChanges) {
  GazeTrace g;
  g.add({{100, 0x2003, 0, ""}});  // a protocol marker, not the gaze
  const auto w = g.window(512, 512);
  EXPECT_EQ(w.stimulus, -1);
  EXPECT_EQ(w.changes, 0);
}

TEST(GazeTrace, SteadyGaze_IsThatStimulus_WithoutChanges) {
  GazeTrace g;
  g.add({on(10, 2)});
  EXPECT_EQ(g.window(600, 512).stimulus, 2);  // [88, 600): all on 2
  EXPECT_EQ(g.window(600, 512).changes, 0);
  EXPECT_EQ(g.window(1000, 512).stimulus, 2);  // the onset before the window still holds
}

TEST(GazeTrace, Switch_TheMajorityWins_AndTheSaccadeCountsAsChanges) {
  GazeTrace g;
  // On 4 until 300, a 40-sample saccade (nothing), then 6 from 340.
  g.add({on(0, 4), off(300), on(340, 6)});
  auto w = g.window(512, 512);  // 4: 300, none: 40, 6: 172
  EXPECT_EQ(w.stimulus, 4);
  EXPECT_EQ(w.changes, 2);
  w = g.window(800, 512);  // [288, 800): 4: 12, none: 40, 6: 460
  EXPECT_EQ(w.stimulus, 6);
  EXPECT_EQ(w.changes, 2);
  w = g.window(1400, 512);  // the changes are behind the window
  EXPECT_EQ(w.stimulus, 6);
  EXPECT_EQ(w.changes, 0);
}

TEST(GazeTrace, MarkersOfLaterChunks_AndOutOfOrder_AreKeptInSampleOrder) {
  GazeTrace g;
  g.add({on(200, 1)});
  g.add({on(100, 3)});  // an earlier change delivered late
  const auto w = g.window(512, 512);  // none: 100, 3: 100, 1: 312
  EXPECT_EQ(w.stimulus, 1);
  EXPECT_EQ(w.changes, 2);
}

}  // namespace
