// The paper's single-target comparison (method.md §9–10) on virtual subjects 1–5: each subject
// calibrated and trained (1 s windows), then the same 8 targets with each method. Prints the
// per-method means the paper reports (reaching time, last-4 distance, deceleration success).
#include <chrono>
#include <cstdio>
#include <map>

#include <gtest/gtest.h>

#include "reach/calib/protocol.hpp"
#include "reach/eeg/virtual_subject.hpp"
#include "reach/sim/sim_arm.hpp"
#include "reach/task/session.hpp"

namespace {

using namespace reach;
using namespace reach::task;

calib::CalibrationModel train_subject(std::uint64_t subject) {
  calib::ProtocolParams protocol;
  eeg::SimulatedClock clock;
  eeg::VirtualSubject vs(eeg::VirtualSubjectConfig::for_subject(subject),
                         std::make_shared<eeg::ScriptedGaze>(calib::gaze_schedule(calib::calibration_schedule(protocol))),
                         clock);
  calib::TrainParams tp;
  tp.features.window_s = 1.0;
  tp.created_utc = "2026-01-01T00:00:00Z";
  return calib::train_from_recording(calib::record_calibration(vs, clock, protocol), tp).model;
}

struct Collect : SessionObserver {
  std::vector<std::pair<TrialInfo, TrialMetrics>> trials;
  void on_trial_ended(const TrialInfo& i, const TrialMetrics& m) override { trials.emplace_back(i, m); }
};

struct Sums {
  double time = 0, last4 = 0, te = 0;
  int hits = 0, trials = 0, decel = 0, failures = 0;
};

TEST(TaskCohort, SingleTarget_FiveSubjects_ThreeMethods) {
  std::map<std::string, Sums> per;
  for (std::uint64_t subject = 1; subject <= 5; ++subject) {
    const calib::CalibrationModel model = train_subject(subject);
    for (const auto method : {core::ControlMethod::proposed, core::ControlMethod::dav, core::ControlMethod::dv}) {
      SessionConfig cfg;
      cfg.method = method;
      cfg.seed = 100 + subject;  // per subject, the same targets for the three methods
      auto clock = std::make_shared<eeg::SimulatedClock>();
      const auto vcfg = eeg::VirtualSubjectConfig::for_subject(subject);
      SessionParts parts;
      parts.clock = clock;
      parts.task_gaze = std::make_shared<eeg::TaskGaze>(eeg::TaskGaze::from(vcfg.subject));
      parts.source = std::make_unique<eeg::VirtualSubject>(vcfg, parts.task_gaze, *clock);
      parts.arm = std::make_unique<sim::SimArm>();
      parts.model = model;
      Collect obs;
      SessionRunner runner(cfg, std::move(parts), obs);
      runner.run();
      ASSERT_EQ(runner.state(), SessionState::finished);
      Sums& s = per[to_string(method)];
      for (const auto& [info, m] : obs.trials) {
        if (m.status == "failed") ++s.failures;
        if (m.status != "hit") continue;
        ++s.hits;
        s.time += *m.reaching_time_s;
        s.last4 += m.last4_distance_px;
        s.te += m.tracking_error_mean_mm;
        s.decel += m.deceleration_success.value_or(false) ? 1 : 0;
      }
      s.trials += 8;
    }
  }
  for (const auto& [name, s] : per) {
    std::printf("%-8s targets hit %d/%d, failed attempts %d, mean reaching %.2f s, last4 %.1f px, decel success "
                "%.1f %%, tracking %.2f mm\n",
                name.c_str(), s.hits, s.trials, s.failures, s.time / s.hits, s.last4 / s.hits, 100.0 * s.decel / s.hits,
                s.te / s.hits);
    EXPECT_GE(s.hits, s.trials * 3 / 4) << name;
  }
}

}  // namespace
