// The study as the paper ran it (subjects 1–4, seed 11, the default paper-like gaze): DV and DAV
// show only the bright stimuli, so near the target their steps' d stays above the proposed
// method's (whose subjects look at the dim ones there); the paper-like gaze makes a few long runs
// per target; and every step carries the gaze that explains it.
#include <cmath>
#include <cstdio>
#include <map>
#include <string>

#include <gtest/gtest.h>

#include "reach/study/gaze.hpp"
#include "reach/study/protocol.hpp"

namespace {

using namespace reach::study;

const StudyResult& study() {
  static const StudyResult r = [] {
    StudyConfig cfg;
    cfg.subjects = 4;
    cfg.seed = 11;
    cfg.jobs = 2;
    return run_study(cfg);
  }();
  return r;
}

TEST(StudyFidelity, DvAndDav_DecodeBrightStimuliNearTheTarget_TheProposedMethodDimOnes) {
  std::map<std::string, std::pair<double, int>> near_d;  // method → (sum of d, steps)
  for (const auto& s : study().all_steps()) {
    if (s.cls < 0 || std::hypot(s.cursor_x_px - s.target_x_px, s.cursor_y_px - s.target_y_px) > 120.0) continue;
    near_d[s.method].first += s.d;
    ++near_d[s.method].second;
    if (s.method != "proposed") {
      EXPECT_TRUE(s.gaze < 0 || s.gaze % 2 == 0) << s.method << " looked at dim stimulus " << s.gaze;
    }
  }
  const double p = near_d["proposed"].first / near_d["proposed"].second;
  for (const char* m : {"dav", "dv"}) {
    const double d = near_d[m].first / near_d[m].second;
    std::printf("mean d within 120 px of the target: %s %.3f, proposed %.3f\n", m, d, p);
    EXPECT_GE(d, p + 0.1) << m;
  }
}

TEST(StudyFidelity, PaperLikeGaze_FewSwitchesPerSingleTargetTrial) {
  const GazeSummary g = summarise_gaze(study().all_steps());
  ASSERT_TRUE(g.any);
  for (int m = 0; m < 3; ++m) {
    std::printf("method %d: median gaze switches %.1f per single-target trial (%d trials), %.1f per multi\n", m,
                g.median_switches[m][0], g.n_trials[m][0], g.median_switches[m][1]);
    EXPECT_LE(g.median_switches[m][0], 4.0) << "method " << m;
  }
  // A steady bright window is decoded as its class far more often than chance (4 classes).
  EXPECT_GT(g.split[0][0].correct_steady, 0.6);
}

TEST(StudyFidelity, StepsCarryTheGaze_OfTheStimulusInTheWindow) {
  int with_gaze = 0, n = 0, decoded_as_gaze = 0, steady = 0;
  for (const auto& s : study().all_steps()) {
    ++n;
    if (s.gaze >= 0) ++with_gaze;
    if (s.gaze >= 0 && s.gaze_changes == 0 && s.cls >= 0) {
      ++steady;
      decoded_as_gaze += s.cls == s.gaze / 2 ? 1 : 0;
    }
  }
  std::printf("%d steps, %d with a gaze, %d steady; %.1f %% of those decoded as the gazed class\n", n, with_gaze,
              steady, 100.0 * decoded_as_gaze / steady);
  EXPECT_GT(with_gaze, 0.9 * n);
  EXPECT_GT(decoded_as_gaze, 0.8 * steady);
}

}  // namespace
