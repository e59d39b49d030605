// The virtual subject, measured from its samples: SSVEP peaks at f and harmonics, the
// luminance ratio, the latency, the display's effect, reproducibility, the gaze policies, and
// plain CCA decoding its gaze well above chance.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <cstring>
#include <numbers>
#include <numeric>
#include <thread>

#include "reach/core/cca.hpp"
#include "reach/core/errors.hpp"
#include "reach/core/filter.hpp"
#include "reach/eeg/source.hpp"
#include "reach/eeg/virtual_subject.hpp"

using namespace reach::eeg;

namespace {

constexpr double kFs = 512.0;
constexpr int kOz = 6, kPz = 0, kO1 = 5, kO2 = 7;

// Only the SSVEP: exact measurements of the model.
VirtualSubjectConfig ssvep_only() {
  VirtualSubjectConfig c;
  c.pink = c.alpha = c.mains = c.sensor = c.artefacts = c.lapses = c.drift = false;
  return c;
}

std::shared_ptr<ScriptedGaze> gaze_from(double t_s, int stimulus) {
  return std::make_shared<ScriptedGaze>(std::vector<ScriptedGaze::Segment>{{t_s, stimulus}});
}

Chunk run(VirtualSubjectConfig cfg, std::shared_ptr<GazePolicy> gaze, double seconds) {
  SimulatedClock clock;
  VirtualSubject vs(std::move(cfg), std::move(gaze), clock);
  return vs.generate(static_cast<std::int64_t>(seconds * kFs));
}

// Complex Fourier coefficient (amplitude of a sinusoid) of channel ch at f_hz over [a, b).
std::complex<double> fourier(const Eigen::MatrixXf& x, int ch, double f_hz, std::int64_t a, std::int64_t b) {
  std::complex<double> acc = 0.0;
  for (std::int64_t n = a; n < b; ++n)
    acc += static_cast<double>(x(ch, n)) *
           std::polar(1.0, -2.0 * std::numbers::pi * f_hz * static_cast<double>(n) / kFs);
  return acc * (2.0 / static_cast<double>(b - a));
}
double amplitude(const Eigen::MatrixXf& x, int ch, double f_hz, std::int64_t a, std::int64_t b) {
  return std::abs(fourier(x, ch, f_hz, a, b));
}

// Median amplitude of the neighbourhood f ± [0.4, 1.5] Hz: the local noise floor.
double noise_floor(const Eigen::MatrixXf& x, int ch, double f_hz, std::int64_t a, std::int64_t b) {
  std::vector<double> v;
  for (double d = 0.4; d <= 1.5; d += 0.1) {
    v.push_back(amplitude(x, ch, f_hz - d, a, b));
    v.push_back(amplitude(x, ch, f_hz + d, a, b));
  }
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace

// ---- randomness ------------------------------------------------------------------------------
TEST(VirtualRng, SameSeed_SameSequence_NormalHasUnitMoments) {
  Rng a(42), b(42), c(43);
  EXPECT_EQ(a.next_u64(), b.next_u64());
  EXPECT_NE(a.next_u64(), c.next_u64());
  Rng r(7);
  double s = 0, s2 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double x = r.normal();
    s += x;
    s2 += x * x;
  }
  EXPECT_NEAR(s / n, 0.0, 0.01);
  EXPECT_NEAR(s2 / n, 1.0, 0.02);
}

TEST(VirtualRng, KnownFirstOutputs_PortableAcrossLibraries) {
  // xoshiro256** seeded by splitmix64 is fully specified: these values never change.
  std::uint64_t sm = 0;
  EXPECT_EQ(splitmix64(sm), 0xE220A8397B1DCDAFull);
  Rng r(0);
  EXPECT_EQ(r.next_u64(), 0x99EC5F36CB75F2B4ull);
  EXPECT_EQ(r.next_u64(), 0xBF6E1F784956452Aull);
  EXPECT_EQ(r.next_u64(), 0x1A5F849D4933E6E0ull);
}

// ---- display ---------------------------------------------------------------------------------
TEST(VirtualDisplay, SampledSinusoid_IsMethodFormula) {
  DisplayModel d;
  const Stimulus s = paper_stimuli()[kUpHigh];
  for (std::int64_t i : {0, 1, 5, 59, 600}) {
    const double want = 255.0 * (1.0 + std::sin(2.0 * std::numbers::pi * 7.0 * static_cast<double>(i) / 60.0)) / 2.0;
    EXPECT_NEAR(shown_luminance(d, s, i), want, 1e-9) << i;
  }
}

TEST(VirtualDisplay, DroppedFrame_HoldsThePreviousImage) {
  DisplayModel d;
  d.dropped_frames = {5, 6};
  const Stimulus s = paper_stimuli()[kRightLow];
  EXPECT_EQ(shown_frame(d, 5), 4);
  EXPECT_EQ(shown_frame(d, 6), 4);
  EXPECT_EQ(shown_frame(d, 7), 7);
  EXPECT_EQ(shown_luminance(d, s, 6), shown_luminance(d, s, 4));
}

// ---- the SSVEP -------------------------------------------------------------------------------
TEST(VirtualSubject, Spectrum_PeaksAtEachHarmonicOfTheGazedStimulus) {
  for (int stim : {kUpHigh, kRightHigh, kDownHigh, kLeftHigh}) {
    const double f = paper_stimuli()[static_cast<std::size_t>(stim)].freq_hz;
    // clean: energy at h·f only, decaying with h
    VirtualSubjectConfig cfg = ssvep_only();
    const Chunk clean = run(cfg, gaze_from(0.0, stim), 10.0);
    const std::int64_t a = 512, b = 4608;  // 8 s: whole cycles of f and 1.5 f
    std::vector<double> amp;
    for (int h = 1; h <= 4; ++h) amp.push_back(amplitude(clean.data, kOz, h * f, a, b));
    for (int h = 1; h < 4; ++h)
      EXPECT_NEAR(amp[static_cast<std::size_t>(h)] / amp[static_cast<std::size_t>(h - 1)],
                  cfg.subject.harmonic_decay, 0.02)
          << "f " << f << " h " << h + 1;
    EXPECT_LT(amplitude(clean.data, kOz, 1.5 * f, a, b), 0.01 * amp[0]);
    // with the full background: the fundamental and 2nd harmonic stand out of the local floor
    const Chunk full = run(VirtualSubjectConfig::for_subject(1), gaze_from(0.0, stim), 40.0);
    for (int h = 1; h <= 2; ++h) {
      const double peak = amplitude(full.data, kOz, h * f, 512, full.n_samples());
      const double floor = noise_floor(full.data, kOz, h * f, 512, full.n_samples());
      EXPECT_GT(peak / floor, 3.0) << "f " << f << " h " << h << " peak " << peak << " floor " << floor;
      std::cout << "[ measured ] stimulus " << f << " Hz, harmonic " << h << ": peak/floor "
                << peak / floor << "\n";
    }
  }
}

TEST(VirtualSubject, Luminance255vs180_AmplitudeRatioIsTheConfiguredOne) {
  for (double ratio : {1.15, 1.4, 2.0}) {
    VirtualSubjectConfig cfg = ssvep_only();
    cfg.subject.brightness_ratio = ratio;
    const Chunk hi = run(cfg, gaze_from(0.0, kDownHigh), 6.0);
    const Chunk lo = run(cfg, gaze_from(0.0, kDownLow), 6.0);
    const double r = amplitude(hi.data, kOz, 9.0, 1024, 3072) / amplitude(lo.data, kOz, 9.0, 1024, 3072);
    EXPECT_NEAR(r, ratio, 0.005 * ratio);
    std::cout << "[ measured ] configured ratio " << ratio << ", measured " << r << "\n";
  }
}

TEST(VirtualSubject, Latency_ResponseStarts014sAfterGazeOnset) {
  VirtualSubjectConfig cfg = ssvep_only();
  const double onset_s = 1.05;  // mid-swing of the 12 Hz flicker (at whole seconds it is at its mean)
  const Chunk c = run(cfg, gaze_from(onset_s, kLeftHigh), 3.0);
  ASSERT_FALSE(c.events.empty());  // the gaze marker is at the onset itself
  EXPECT_EQ(c.events[0].code, kGazeEventBase + kLeftHigh);
  const std::int64_t onset = c.events[0].sample;
  EXPECT_EQ(onset, static_cast<std::int64_t>(std::ceil(onset_s * kFs)));
  std::int64_t first = -1;
  for (std::int64_t n = 0; n < c.n_samples() && first < 0; ++n)
    if (std::abs(c.data(kOz, n)) > 1e-6f) first = n;
  ASSERT_GE(first, 0);
  const double latency = static_cast<double>(first - onset) / kFs;
  EXPECT_NEAR(latency, 0.14, 1.0 / kFs);
  std::cout << "[ measured ] latency " << latency << " s\n";
  // short build-up: above 90 % of the steady amplitude within 0.4 s of the response onset
  const double steady = amplitude(c.data, kOz, 12.0, 1280, 1536);
  const double early = amplitude(c.data, kOz, 12.0, first + 205, first + 205 + 128);
  EXPECT_GT(early, 0.9 * steady);
}

// Regan's apparent latency: the response phase falls by 2π·f·L with the stimulus frequency.
// The display's frame hold delays the shown sinusoid by half a frame, so L = 0.14 s + 1/(2R).
TEST(VirtualSubject, ApparentLatencyFromPhaseSlope_Is014sPlusHalfAFrame) {
  const auto phase_slope_latency = [](const VirtualSubjectConfig& cfg, double seconds) {
    std::vector<double> f, ph;
    for (int stim : {kUpHigh, kRightHigh, kDownHigh, kLeftHigh}) {
      const Chunk c = run(cfg, gaze_from(0.0, stim), seconds);
      const double fs = paper_stimuli()[static_cast<std::size_t>(stim)].freq_hz;
      f.push_back(fs);
      ph.push_back(std::arg(fourier(c.data, kOz, fs, 512, c.n_samples())));
    }
    for (std::size_t i = 1; i < ph.size(); ++i) {  // unwrap: each step (≤ 3 Hz) is below π
      while (ph[i] - ph[i - 1] > std::numbers::pi) ph[i] -= 2 * std::numbers::pi;
      while (ph[i] - ph[i - 1] < -std::numbers::pi) ph[i] += 2 * std::numbers::pi;
    }
    const double mf = std::accumulate(f.begin(), f.end(), 0.0) / 4, mp = std::accumulate(ph.begin(), ph.end(), 0.0) / 4;
    double sxy = 0, sxx = 0;
    for (std::size_t i = 0; i < 4; ++i) sxy += (f[i] - mf) * (ph[i] - mp), sxx += (f[i] - mf) * (f[i] - mf);
    return -(sxy / sxx) / (2 * std::numbers::pi);  // least-squares slope, rad/Hz → s
  };
  const double expected = 72.0 / kFs + 1.0 / 120.0;  // latency rounded to samples + half a frame
  const double clean = phase_slope_latency(ssvep_only(), 10.0);
  EXPECT_NEAR(clean, expected, 0.002);
  const double noisy = phase_slope_latency(VirtualSubjectConfig::for_subject(1), 60.0);
  EXPECT_NEAR(noisy, expected, 0.015);
  std::cout << "[ measured ] apparent latency (phase slope 7-12 Hz): clean " << clean << " s, with background "
            << noisy << " s (expected " << expected << " s = 0.14 s at 512 Hz + half a 60 Hz frame)\n";
}

TEST(VirtualSubject, SpatialDistribution_StrongestOccipitalWeakestPz) {
  const Chunk c = run(ssvep_only(), gaze_from(0.0, kRightHigh), 4.0);
  const double oz = amplitude(c.data, kOz, 8.0, 512, 2048);
  const double o1 = amplitude(c.data, kO1, 8.0, 512, 2048);
  const double o2 = amplitude(c.data, kO2, 8.0, 512, 2048);
  const double pz = amplitude(c.data, kPz, 8.0, 512, 2048);
  for (int ch = 0; ch < kChannels; ++ch) EXPECT_LE(amplitude(c.data, ch, 8.0, 512, 2048), oz * 1.0001);
  EXPECT_GT(o1, 2.0 * pz);
  EXPECT_GT(o2, 2.0 * pz);
}

TEST(VirtualSubject, Display5994Hz_ShiftsTheResponseFrequency) {
  VirtualSubjectConfig ideal = ssvep_only();
  VirtualSubjectConfig ntsc = ssvep_only();
  ntsc.display.refresh_hz = 59.94;  // the stimulus program still assumes R = 60
  const Chunk a = run(ideal, gaze_from(0.0, kUpHigh), 60.0);
  const Chunk b = run(ntsc, gaze_from(0.0, kUpHigh), 60.0);
  const auto peak = [](const Chunk& c) {
    double best = 0, best_f = 0;
    for (double f = 6.98; f <= 7.02; f += 0.0005) {
      const double v = amplitude(c.data, kOz, f, 512, c.n_samples());
      if (v > best) best = v, best_f = f;
    }
    return best_f;
  };
  const double fa = peak(a), fb = peak(b);
  EXPECT_NEAR(fa, 7.0, 0.001);
  EXPECT_NEAR(fb, 7.0 * 59.94 / 60.0, 0.001);
  std::cout << "[ measured ] SSVEP peak at 60 Hz display " << fa << " Hz, at 59.94 Hz " << fb << " Hz\n";
  // measured correctly by the browser (R = 59.94): back at 7 Hz
  ntsc.display.assumed_refresh_hz = 59.94;
  EXPECT_NEAR(peak(run(ntsc, gaze_from(0.0, kUpHigh), 60.0)), 7.0, 0.001);
}

TEST(VirtualSubject, DroppedFrames_WeakenAndChangeTheResponse) {
  VirtualSubjectConfig ideal = ssvep_only();
  VirtualSubjectConfig drops = ssvep_only();
  drops.display.drop_probability = 0.2;
  const Chunk a = run(ideal, gaze_from(0.0, kLeftHigh), 10.0);
  const Chunk b = run(drops, gaze_from(0.0, kLeftHigh), 10.0);
  const double amp_a = amplitude(a.data, kOz, 12.0, 512, 5120);
  const double amp_b = amplitude(b.data, kOz, 12.0, 512, 5120);
  EXPECT_LT(amp_b, 0.97 * amp_a);
  EXPECT_GT((a.data - b.data).cwiseAbs().maxCoeff(), 0.05f * static_cast<float>(amp_a));
  std::cout << "[ measured ] 12 Hz amplitude, ideal display " << amp_a << " uV, 20 % dropped frames "
            << amp_b << " uV\n";
}

TEST(VirtualSubject, AttentionLapse_ScalesTheSsvepByLapseGain) {
  VirtualSubjectConfig cfg = ssvep_only();
  cfg.lapses = true;
  cfg.subject.lapse_rate_hz = 0.1;
  cfg.subject.lapse_duration_s = 2.0;
  cfg.subject.lapse_gain = 0.25;
  const Chunk c = run(cfg, gaze_from(0.0, kDownHigh), 60.0);
  const Event* lapse = nullptr;
  for (const auto& e : c.events)
    if (e.code == kLapseEvent && e.sample > 2 * 512 && e.sample + 3 * 512 < c.n_samples()) {
      lapse = &e;
      break;
    }
  ASSERT_NE(lapse, nullptr);
  const std::int64_t delay = 72;  // 0.14 s
  const double in = amplitude(c.data, kOz, 9.0, lapse->sample + delay + 256, lapse->sample + delay + 1024);
  const double before = amplitude(c.data, kOz, 9.0, lapse->sample - 768, lapse->sample);
  EXPECT_NEAR(in / before, 0.25, 0.01);
}

TEST(VirtualSubject, GainDrift_LogNormalWithUnitMeanPower_BrightVariesMoreInMicrovolts) {
  // 1 s windows of a steady bright and a steady dim gaze with the same noise seed (the same
  // drift): the log-amplitudes vary by ssvep_modulation, the mean power stays that without the
  // drift, and the µV spread scales with the amplitude (the bright one's is the larger).
  auto windows = [](int stimulus, bool drift) {
    VirtualSubjectConfig cfg = ssvep_only();
    cfg.drift = drift;
    const Chunk c = run(cfg, gaze_from(0.0, stimulus), 400.0);
    std::vector<double> a;
    for (std::int64_t w = 2; w < 400; ++w) a.push_back(amplitude(c.data, kOz, 7.0, w * 512, (w + 1) * 512));
    return a;
  };
  auto mean = [](const std::vector<double>& v, auto f) {
    double s = 0;
    for (double x : v) s += f(x);
    return s / static_cast<double>(v.size());
  };
  const auto bright = windows(kUpHigh, true), dim = windows(kUpLow, true), fixed = windows(kUpHigh, false);
  const double log_mean = mean(bright, [](double x) { return std::log(x); });
  const double log_sd = std::sqrt(mean(bright, [&](double x) { return (std::log(x) - log_mean) * (std::log(x) - log_mean); }));
  const double m = SubjectParams{}.ssvep_modulation;
  // A 1 s window averages a process with a 0.8 s time constant: a little less spread.
  EXPECT_GT(log_sd, 0.7 * m);
  EXPECT_LT(log_sd, 1.05 * m);
  const double power = mean(bright, [](double x) { return x * x; });
  const double power_fixed = mean(fixed, [](double x) { return x * x; });
  EXPECT_NEAR(power / power_fixed, 1.0, 0.15);  // 400 s of a 0.8 s process: ~±10 % of chance
  auto sd = [&](const std::vector<double>& v) {
    const double mu = mean(v, [](double x) { return x; });
    return std::sqrt(mean(v, [&](double x) { return (x - mu) * (x - mu); }));
  };
  const double ratio = SubjectParams{}.brightness_ratio;
  EXPECT_NEAR(sd(bright) / sd(dim), ratio, 0.02 * ratio);  // same gain sequence, scaled responses
  EXPECT_NEAR(sd(fixed), 0.0, 1e-3 * mean(fixed, [](double x) { return x; }));
  std::cout << "[ measured ] log-sd of 1 s amplitudes " << log_sd << ", power ratio " << power / power_fixed
            << ", bright/dim spread " << sd(bright) / sd(dim) << "\n";
}

// ---- reproducibility -------------------------------------------------------------------------
TEST(VirtualSubject, SameSeed_BitForBitIdenticalWhateverTheChunking) {
  const auto cfg = VirtualSubjectConfig::for_subject(3);
  const auto sched = std::vector<ScriptedGaze::Segment>{{0.5, kUpHigh}, {3.0, kLeftLow}, {5.0, kNoGaze}};
  SimulatedClock clock;
  VirtualSubject a(cfg, std::make_shared<ScriptedGaze>(sched), clock);
  VirtualSubject b(cfg, std::make_shared<ScriptedGaze>(sched), clock);
  const Chunk whole = a.generate(30 * 512);
  Eigen::MatrixXf pieces(kChannels, whole.n_samples());
  std::vector<Event> ev;
  for (std::int64_t at = 0; at < whole.n_samples();) {
    const std::int64_t n = std::min<std::int64_t>(37, whole.n_samples() - at);
    Chunk c = b.generate(n);
    pieces.middleCols(at, n) = c.data;
    for (auto& e : c.events) ev.push_back(e);
    at += n;
  }
  EXPECT_EQ(std::memcmp(whole.data.data(), pieces.data(), sizeof(float) * static_cast<std::size_t>(whole.data.size())), 0);
  ASSERT_EQ(ev.size(), whole.events.size());
  for (std::size_t i = 0; i < ev.size(); ++i) {
    EXPECT_EQ(ev[i].sample, whole.events[i].sample);
    EXPECT_EQ(ev[i].code, whole.events[i].code);
  }
  auto other = cfg;
  other.noise_seed += 1;
  VirtualSubject c(other, std::make_shared<ScriptedGaze>(sched), clock);
  EXPECT_GT((c.generate(30 * 512).data - whole.data).cwiseAbs().maxCoeff(), 1.0f);
}

TEST(VirtualSubject, Background_HasArtefactMarkersAndPlausibleAmplitude) {
  auto cfg = VirtualSubjectConfig::for_subject(2);
  cfg.subject.blink_rate_hz = 0.5;
  cfg.subject.muscle_rate_hz = 0.2;
  const Chunk c = run(cfg, nullptr, 60.0);
  int blinks = 0, muscle = 0;
  for (const auto& e : c.events) {
    blinks += e.code == kBlinkEvent;
    muscle += e.code == kMuscleEvent;
  }
  EXPECT_GT(blinks, 10);
  EXPECT_GT(muscle, 3);
  for (int ch = 0; ch < kChannels; ++ch) {
    const double rms = std::sqrt(c.data.row(ch).cast<double>().squaredNorm() / static_cast<double>(c.n_samples()));
    EXPECT_GT(rms, 3.0);
    EXPECT_LT(rms, 60.0);
  }
  // mains and alpha are there
  EXPECT_GT(amplitude(c.data, kOz, 50.0, 0, c.n_samples()), 0.3 * cfg.subject.mains_uv * cfg.subject.mains_weight[kOz]);
  const double alpha = amplitude(c.data, 2, cfg.subject.alpha_hz, 0, c.n_samples());
  EXPECT_GT(alpha, 2.0 * amplitude(c.data, 2, cfg.subject.alpha_hz + 6.0, 0, c.n_samples()));
}

TEST(VirtualSubject, NeighbouringChannels_NoiseIsSpatiallyCorrelated) {
  VirtualSubjectConfig cfg;
  cfg.ssvep = cfg.alpha = cfg.mains = cfg.sensor = cfg.artefacts = false;
  const Chunk c = run(cfg, nullptr, 20.0);
  const auto corr = [&](int i, int j) {
    Eigen::VectorXd a = c.data.row(i).cast<double>().transpose(), b = c.data.row(j).cast<double>().transpose();
    a.array() -= a.mean();
    b.array() -= b.mean();
    return a.dot(b) / (a.norm() * b.norm());
  };
  EXPECT_GT(corr(5, 6), 0.3);           // O1–Oz, 2.5 cm apart
  EXPECT_LT(corr(4, 8), corr(5, 6));   // PO7–PO8, 11 cm apart
}

TEST(VirtualSubject, BackgroundNoise_SpectrumFallsAsOneOverF) {
  VirtualSubjectConfig cfg;
  cfg.ssvep = cfg.alpha = cfg.mains = cfg.sensor = cfg.artefacts = false;
  const Chunk c = run(cfg, nullptr, 64.0);
  // mean power over 2 s segments at octave-spaced frequencies, then the log-log slope
  std::vector<double> lf, lp;
  for (double f : {2.0, 4.0, 8.0, 16.0, 32.0, 64.0}) {
    double p = 0;
    for (std::int64_t a = 0; a + 1024 <= c.n_samples(); a += 1024) p += std::norm(fourier(c.data, kOz, f, a, a + 1024));
    lf.push_back(std::log(f));
    lp.push_back(std::log(p));
  }
  const double mf = std::accumulate(lf.begin(), lf.end(), 0.0) / 6, mp = std::accumulate(lp.begin(), lp.end(), 0.0) / 6;
  double sxy = 0, sxx = 0;
  for (int i = 0; i < 6; ++i) sxy += (lf[i] - mf) * (lp[i] - mp), sxx += (lf[i] - mf) * (lf[i] - mf);
  const double slope = sxy / sxx;
  EXPECT_NEAR(slope, -1.0, 0.25);
  std::cout << "[ measured ] background log-log spectral slope " << slope << "\n";
}

TEST(VirtualSubject, Alpha_WaxesAndWanes) {
  VirtualSubjectConfig cfg;
  cfg.ssvep = cfg.pink = cfg.mains = cfg.sensor = cfg.artefacts = false;
  const Chunk c = run(cfg, nullptr, 60.0);
  double lo = 1e9, hi = 0;
  for (std::int64_t a = 0; a + 512 <= c.n_samples(); a += 512) {
    const double v = amplitude(c.data, 2, cfg.subject.alpha_hz, a, a + 512);
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  EXPECT_GT(hi / lo, 3.0);  // 1 s alpha amplitude varies several-fold over a minute
}

TEST(VirtualSubject, Cohort_SubjectsDifferAndAreReproducible) {
  const SubjectParams a = cohort_subject(1), b = cohort_subject(2), a2 = cohort_subject(1);
  EXPECT_EQ(a.ssvep_uv, a2.ssvep_uv);
  EXPECT_EQ(a.brightness_ratio, a2.brightness_ratio);
  EXPECT_NE(a.ssvep_uv, b.ssvep_uv);
  EXPECT_NE(a.alpha_uv, b.alpha_uv);
  EXPECT_NE(a.lapse_rate_hz, b.lapse_rate_hz);
  EXPECT_NE(a.near_threshold_px, b.near_threshold_px);
  EXPECT_GE(a.brightness_ratio, 1.0);
}

TEST(VirtualSubject, BadParameters_InvalidArgumentNamesTheField) {
  SimulatedClock clock;
  VirtualSubjectConfig cfg;
  cfg.subject.brightness_ratio = 0.5;
  try {
    VirtualSubject vs(cfg, nullptr, clock);
    FAIL();
  } catch (const reach::InvalidArgument& e) {
    EXPECT_EQ(e.param(), "brightness_ratio");
    EXPECT_NE(std::string(e.what()).find("0.5"), std::string::npos);
  }
  VirtualSubjectConfig bad_display;
  bad_display.display.refresh_hz = 0;
  EXPECT_THROW(VirtualSubject(bad_display, nullptr, clock), reach::InvalidArgument);
  EXPECT_THROW(ScriptedGaze({{1.0, 0}, {0.5, 1}}), reach::InvalidArgument);
  EXPECT_THROW(ScriptedGaze({{1.0, 9}}), reach::InvalidArgument);
}

// ---- timing through the clock ----------------------------------------------------------------
TEST(VirtualSubject, SimulatedClock_DeliversExactlyWhatIsDueInBlocks) {
  SimulatedClock clock;
  VirtualSubject vs(ssvep_only(), nullptr, clock);
  SourceReader reader(vs, clock);
  reader.pump();
  EXPECT_EQ(reader.pull().n_samples(), 0);
  std::int64_t total = 0;
  for (int step = 0; step < 20; ++step) {  // 10 s in 0.5 s steps, as the session loop does
    clock.advance(0.5);
    reader.pump();
    const Pulled p = reader.pull();
    EXPECT_TRUE(p.issues.empty());
    for (const auto& c : p.chunks) {
      EXPECT_EQ(c.n_samples(), 32);
      EXPECT_LE(c.timestamp_s, clock.now_s());
    }
    total += p.n_samples();
  }
  EXPECT_EQ(total, 5120);
}

TEST(VirtualSubject, ConsumerTooSlow_NothingLostButLaggingReported) {
  SimulatedClock clock;
  VirtualSubject vs(ssvep_only(), nullptr, clock);
  SourceReader reader(vs, clock, ReaderLimits{1024, 512, 1.0, 1.0});
  clock.advance(10.0);  // the loop was away for 10 s; the ring holds 2 s
  reader.pump();
  Pulled p = reader.pull();
  EXPECT_EQ(p.n_samples(), 1024);
  ASSERT_EQ(p.issues.size(), 1u);
  EXPECT_EQ(p.issues[0].kind, StreamIssueKind::lagging);
  EXPECT_NEAR(p.issues[0].lag_s, 8.0, 1e-9);
  std::int64_t total = p.n_samples();
  for (int i = 0; i < 10; ++i) {
    reader.pump();
    p = reader.pull();
    for (const auto& s : p.issues) EXPECT_NE(s.kind, StreamIssueKind::gap);
    total += p.n_samples();
  }
  EXPECT_EQ(total, 5120);  // it catches up, every sample delivered once
  EXPECT_EQ(reader.ring().dropped_samples_total(), 0);
}

TEST(VirtualSubject, RealTimeClock_PacesTheStream) {
  SteadyClock clock;
  VirtualSubject vs(ssvep_only(), nullptr, clock);
  SourceReader reader(vs, clock);
  clock.sleep_until(0.2);
  reader.pump();
  const auto n = reader.pull().n_samples();
  EXPECT_GE(n, 64);   // 0.2 s = 102 samples, whole blocks of 32
  EXPECT_LE(n, 160);  // but not more than the time allows
}

// ---- gaze policies ---------------------------------------------------------------------------
TEST(TaskGaze, Choose_FollowsThePapersInstructions) {
  const ScreenPoint centre{530, 310};
  const double thr = 100;
  EXPECT_EQ(TaskGaze::choose(centre, {900, 300}, thr), kRightHigh);  // far right
  EXPECT_EQ(TaskGaze::choose(centre, {100, 330}, thr), kLeftHigh);   // far left
  EXPECT_EQ(TaskGaze::choose(centre, {560, 40}, thr), kUpHigh);      // far up (y down)
  EXPECT_EQ(TaskGaze::choose(centre, {500, 600}, thr), kDownHigh);   // far down
  EXPECT_EQ(TaskGaze::choose(centre, {580, 300}, thr), kRightLow);   // near: the dim one
  EXPECT_EQ(TaskGaze::choose(centre, {520, 250}, thr), kUpLow);
  EXPECT_EQ(TaskGaze::choose(centre, {490, 330}, thr), kLeftLow);
  EXPECT_EQ(TaskGaze::choose(centre, {540, 390}, thr), kDownLow);
  // the axis with the larger error wins even when the other is large too
  EXPECT_EQ(TaskGaze::choose({100, 100}, {700, 500}, thr), kRightHigh);
  EXPECT_EQ(TaskGaze::choose({100, 100}, {500, 600}, thr), kDownHigh);
  // the threshold is the subject's: 99 px is near for 100, far for 90
  EXPECT_EQ(TaskGaze::choose(centre, {629, 310}, 100), kRightLow);
  EXPECT_EQ(TaskGaze::choose(centre, {629, 310}, 90), kRightHigh);
}

// The stimulus the gaze settles on for a cursor and target (reaction and saccade waited out).
int settled(TaskGaze& g, ScreenPoint cursor, ScreenPoint target, double& t) {
  g.set_task(cursor, target);
  g.gaze(t);
  t += 1.0;
  return g.gaze(t);
}

TEST(TaskGaze, AxisRuns_StayOnOneAxisUntilItsErrorIsWithinTolerance_ThenTurn) {
  TaskGaze::Params p{0.3, 0.1, 100};
  p.path = GazePath::axis_runs;
  p.axis_tolerance_px = 20;
  TaskGaze g(p);
  double t = 0;
  // Target 300 px right and 200 px down: the run starts on the larger error (horizontal) ...
  EXPECT_EQ(settled(g, {100, 100}, {400, 300}, t), kRightHigh);
  // ... and stays on it while the other error is now the larger (larger_error would turn here).
  EXPECT_EQ(settled(g, {300, 100}, {400, 300}, t), kRightHigh);
  EXPECT_EQ(TaskGaze::choose({300, 100}, {400, 300}, 100), kDownHigh);
  // Within 20 px horizontally: turn down; near the target the dim one.
  EXPECT_EQ(settled(g, {385, 100}, {400, 300}, t), kDownHigh);
  EXPECT_EQ(settled(g, {385, 220}, {400, 300}, t), kDownLow);
  // The horizontal error grew back (a wrong step) while the vertical run goes on: stay down ...
  EXPECT_EQ(settled(g, {360, 250}, {400, 300}, t), kDownLow);
  // ... until the vertical error is within tolerance: then turn back to the horizontal.
  EXPECT_EQ(settled(g, {360, 290}, {400, 300}, t), kRightLow);
  // Both within tolerance: the eyes stay where they are.
  EXPECT_EQ(settled(g, {395, 290}, {400, 300}, t), kRightLow);
  EXPECT_EQ(settled(g, {405, 310}, {400, 300}, t), kLeftLow);  // the same axis, the other side
  // A new target starts a new run on its larger error.
  EXPECT_EQ(settled(g, {400, 300}, {420, 20}, t), kUpHigh);
}

TEST(TaskGaze, WithoutDimStimuli_TheBrightOneAtEveryDistance) {
  TaskGaze::Params p{0.3, 0.1, 100};
  p.dim_stimuli = false;
  TaskGaze g(p);
  double t = 0;
  EXPECT_EQ(settled(g, {530, 310}, {580, 300}, t), kRightHigh);  // near: would be kRightLow
  EXPECT_EQ(TaskGaze::choose({530, 310}, {520, 250}, 100, false), kUpHigh);
  EXPECT_EQ(gaze_path_from_string("axis_runs"), GazePath::axis_runs);
  EXPECT_THROW(gaze_path_from_string("zigzag"), reach::InvalidArgument);
}

TEST(TaskGaze, Timing_ReactionThenSaccadeThenNewStimulus) {
  TaskGaze g(TaskGaze::Params{0.3, 0.1, 100});
  EXPECT_EQ(g.gaze(0.0), kNoGaze);
  g.set_task({530, 310}, {900, 310});
  EXPECT_EQ(g.gaze(1.0), kNoGaze);   // sees the task at 1.0 s
  EXPECT_EQ(g.gaze(1.29), kNoGaze);  // still reacting
  EXPECT_EQ(g.gaze(1.35), kNoGaze);  // in the saccade
  EXPECT_EQ(g.gaze(1.41), kRightHigh);
  g.set_task({850, 310}, {900, 310});  // now near
  EXPECT_EQ(g.gaze(2.0), kRightHigh);
  EXPECT_EQ(g.gaze(2.31), kNoGaze);
  EXPECT_EQ(g.gaze(2.41), kRightLow);
  g.set_task({850, 310}, {860, 310});  // same stimulus: nothing moves
  EXPECT_EQ(g.gaze(3.0), kRightLow);
  EXPECT_EQ(g.gaze(3.5), kRightLow);
  g.clear_task();
  EXPECT_EQ(g.gaze(4.0), kRightLow);
  EXPECT_EQ(g.gaze(4.5), kNoGaze);
}

TEST(TaskGaze, DrivesTheSubject_SsvepOfTheChosenStimulus) {
  auto cfg = ssvep_only();
  auto policy = std::make_shared<TaskGaze>(TaskGaze::from(cfg.subject));
  policy->set_task({530, 310}, {530, 20});  // target far above: up, bright
  SimulatedClock clock;
  VirtualSubject vs(cfg, policy, clock);
  const Chunk c = vs.generate(4 * 512);
  ASSERT_FALSE(c.events.empty());
  EXPECT_EQ(c.events[0].code, kGazeEventBase + kUpHigh);
  EXPECT_NEAR(static_cast<double>(c.events[0].sample) / kFs,
              cfg.subject.reaction_time_s + cfg.subject.gaze_switch_s, 2.0 / kFs);
  EXPECT_GT(amplitude(c.data, kOz, 7.0, 1024, 2048), 20.0 * amplitude(c.data, kOz, 8.0, 1024, 2048));
}

TEST(ExternalGaze, SetFromAnotherThread_TheSubjectFollows) {
  auto cfg = ssvep_only();
  auto policy = std::make_shared<ExternalGaze>();
  SimulatedClock clock;
  VirtualSubject vs(cfg, policy, clock);
  vs.generate(512);
  std::thread([&] { policy->set(kDownLow); }).join();
  const Chunk c = vs.generate(3 * 512);
  ASSERT_FALSE(c.events.empty());
  EXPECT_EQ(c.events[0].code, kGazeEventBase + kDownLow);
  EXPECT_EQ(c.events[0].sample, 512);
  EXPECT_GT(amplitude(c.data, kOz, 9.0, 512, 1536), 0.3 * cfg.subject.ssvep_uv);
  try {
    policy->set(8);
    FAIL();
  } catch (const reach::InvalidArgument& e) {
    EXPECT_EQ(e.param(), "stimulus");
  }
}

// ---- decoding ----------------------------------------------------------------------------------
TEST(VirtualSubject, PlainCca1sWindows_DecodesTheGazeWellAboveChance) {
  using namespace reach::core;
  const std::vector<double> freqs = {7.0, 8.0, 9.0, 12.0};
  const CcaReferenceSet refs(freqs, 5, 512, kFs);
  const Sos band = butter_bandpass(4, 5.0, 60.0, kFs);
  const double trial_s = 4.0;
  double sum = 0;
  const int n_subjects = 5;
  for (int subject = 1; subject <= n_subjects; ++subject) {
    std::vector<ScriptedGaze::Segment> sched;
    const int n_trials = 16;  // 2 blocks × 8 stimuli
    for (int k = 0; k < n_trials; ++k) sched.push_back({trial_s * k, k % 8});
    const Chunk c = run(VirtualSubjectConfig::for_subject(static_cast<std::uint64_t>(subject)),
                        std::make_shared<ScriptedGaze>(sched), trial_s * n_trials + 1.0);
    int correct = 0, total = 0;
    for (int k = 0; k < n_trials; ++k) {
      for (int w = 0; w < 4; ++w) {
        // method.md §2: a window starting at t uses samples from t + 0.14 s
        const auto start = static_cast<Eigen::Index>(std::llround((trial_s * k + w + 0.14) * kFs));
        const Eigen::MatrixXd x = sosfiltfilt(band, c.data.middleCols(start, 512).cast<double>());
        Eigen::Index best = 0;
        refs.correlations(x).maxCoeff(&best);
        correct += best == (k % 8) / 2;
        ++total;
      }
    }
    const double acc = static_cast<double>(correct) / total;
    std::cout << "[ measured ] subject " << subject << ": 4-class CCA accuracy, 1 s windows: " << acc << "\n";
    EXPECT_GT(acc, 0.5) << "subject " << subject;
    sum += acc;
  }
  std::cout << "[ measured ] mean over " << n_subjects << " subjects: " << sum / n_subjects << "\n";
  EXPECT_GT(sum / n_subjects, 0.7);
}
