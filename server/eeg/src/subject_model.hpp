#pragma once
// The virtual subject's generator: its state and the pieces of one sample (gaze and attention,
// the SSVEP, the background), shared by the files that implement them. Private to reach_eeg.
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "reach/eeg/virtual_subject.hpp"

namespace reach::eeg {
namespace subject_detail {

struct Cplx {
  double re = 0.0, im = 0.0;
};
inline Cplx mul(Cplx a, Cplx b) { return {a.re * b.re - a.im * b.im, a.re * b.im + a.im * b.re}; }
inline Cplx polar1(double phase) { return {std::cos(phase), std::sin(phase)}; }

// Phase 2π·f·n/fs reduced exactly, so rotators can be re-anchored without drift.
inline double phase_at(double f_hz, std::int64_t n, double fs) {
  return 2.0 * std::numbers::pi * (std::fmod(f_hz * static_cast<double>(n), fs) / fs);
}

// A phasor e^{j2πf n/fs} advanced by multiplication, re-anchored every kAnchor samples so
// that its value depends only on n (chunking never changes the output).
struct Rotator {
  static constexpr std::int64_t kAnchor = 256;
  double f_hz = 0.0, fs = 1.0;
  Cplx z, step;
  void init(double f, double srate) {
    f_hz = f;
    fs = srate;
    step = polar1(2.0 * std::numbers::pi * f / srate);
  }
  // Value at sample n; call for n, n+1, n+2, …
  Cplx at(std::int64_t n) {
    if (n % kAnchor == 0) z = polar1(phase_at(f_hz, n, fs));
    else z = mul(z, step);
    return z;
  }
};

// Electrode positions on a flattened posterior scalp (cm), for the spatial correlation.
inline constexpr std::array<std::array<double, 2>, kChannels> kPos = {{
    {0.0, 0.0}, {-2.8, -2.8}, {0.0, -3.0}, {2.8, -2.8}, {-5.5, -3.5},
    {-2.5, -5.8}, {0.0, -6.2}, {2.5, -5.8}, {5.5, -3.5}}};
inline constexpr ChannelArray kBlinkWeight = {1.0, 0.6, 0.65, 0.6, 0.4, 0.3, 0.3, 0.3, 0.4};
inline constexpr ChannelArray kMuscleWeight = {0.2, 0.3, 0.2, 0.3, 1.0, 0.5, 0.3, 0.5, 1.0};

// 1/f shaping: first-order pole/zero pairs, poles log-spaced ×4, each zero one octave above
// its pole, which gives −10 dB/decade between about 0.6 and 150 Hz.
inline constexpr int kPinkSections = 5;
inline constexpr std::array<double, kPinkSections> kPinkPoleHz = {0.4, 1.6, 6.4, 25.6, 102.4};

// Throws InvalidArgument naming the first display field out of range.
void validate_display(const DisplayModel& d);

}  // namespace subject_detail

struct VirtualSubject::Impl {
  using Cplx = subject_detail::Cplx;
  using Rotator = subject_detail::Rotator;
  static constexpr int kPinkSections = subject_detail::kPinkSections;

  VirtualSubjectConfig cfg;
  std::shared_ptr<GazePolicy> policy;
  double fs;
  std::int64_t n = 0;  // next sample

  // gaze and attention, delayed by the visual latency
  std::int64_t delay = 0;
  struct Seen {
    int gaze = kNoGaze;
    double attention = 0.0;
  };
  std::vector<Seen> history;
  int last_gaze = kNoGaze;
  bool gaze_reported = false;

  // attention lapses
  Rng lapse_rng;
  std::int64_t next_lapse = -1, lapse_end = -1;

  // SSVEP, per stimulus
  struct Stim {
    Rotator rot;
    std::array<Cplx, 3> stage{};  // build-up low-pass of the demodulated, weighted drive
    std::array<double, 3> wstage{};  // the same low-pass of the weight alone
    double lum = 0.0, mean_lum = 0.0;
    int n_harm = 0;
    bool active = false;
  };
  std::vector<Stim> stims;
  std::vector<Cplx> harm_coef;  // A_h e^{jφ_h}
  double stage_a = 0.0, stage_b = 0.0;
  double gamma = 1.0;
  std::int64_t cached_vsync = -1;
  std::array<double, kChannels> ssvep_cos{}, ssvep_sin{};

  // background
  Rng noise_rng;
  Rng event_rng;
  std::array<double, kPinkSections> pink_p{}, pink_z{};
  std::array<std::array<double, 2 * kPinkSections>, kChannels> pink_state{};
  double pink_scale = 0.0;
  Eigen::Matrix<double, kChannels, kChannels> pink_mix;
  double alpha_a1 = 0, alpha_a2 = 0, alpha_scale = 0, alpha_y1 = 0, alpha_y2 = 0;
  double env_a = 0, env_b = 0, env_s = 0;
  Rng gain_rng;
  double gain_a = 0, gain_b = 0, gain_s = 0;  // the SSVEP's slow log-normal gain
  Rotator mains_rot;
  std::int64_t next_blink = -1, blink_start = -1, blink_len = 0;
  double blink_amp = 0.0;
  std::int64_t next_muscle = -1, muscle_start = -1, muscle_len = 0;
  std::array<double, kChannels> muscle_prev{};

  std::vector<Event> pending_events;

  // The background of one sample, before the spatial mixing.
  struct Background {
    std::array<double, kChannels> pink{};
    double alpha = 0.0, mains = 0.0, blink = 0.0, muscle_env = 0.0;
    bool muscle_on = false;
  };

  Impl(VirtualSubjectConfig c, std::shared_ptr<GazePolicy> p);

  static double sq(double x) { return x * x; }

  // subject_ssvep.cpp: build-up, harmonics, per-stimulus drive and the slow gain.
  void init_ssvep();
  void refresh_frame(std::int64_t vsync);
  Cplx ssvep_response(const Seen& seen);  // what the cortex answers to what it saw

  // subject_background.cpp: 1/f noise, alpha, mains and the artefacts.
  void init_background();
  double pink_step(std::array<double, 2 * kPinkSections>& st, double x) const;
  Background background();  // draws the artefacts that start at this sample

  void event(std::int64_t sample, int code, std::int64_t dur, std::string label);
  Seen attend();  // the gaze and attention now, and those the cortex sees (delay samples ago)
  void step(float* out);  // one sample of all channels into out[0..8]
};

}  // namespace reach::eeg
