// Behaviour of the SSVEP decoders (CCA, FBCCA, TRCA, eTRCA, FB-TRCA) on seeded synthetic
// SSVEP: when each one applies (phase-locked vs free-running stimulation), how it compares
// with plain CCA, the published formulas (Chen 2015, Nakanishi 2018), and the estimator
// contract (fit / scores / predict, typed errors).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <memory>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "reach/core/cca.hpp"
#include "reach/core/decoder.hpp"
#include "reach/core/errors.hpp"
#include "reach/core/fbcca.hpp"
#include "reach/core/filter.hpp"
#include "reach/core/trca.hpp"

namespace {

using reach::core::CcaDecoder;
using reach::core::CcaParams;
using reach::core::Decoder;
using reach::core::FilterBank;
using reach::core::FilterBankParams;
using reach::core::TrcaDecoder;
using reach::core::TrcaParams;

constexpr double kPi = std::numbers::pi;
constexpr double kSrate = 256.0;

// ---------------------------------------------------------------------------------------
// Synthetic SSVEP.
//
// One "subject" (a seed) fixes the spatial patterns: each stimulus harmonic h reaches the
// channels through its own pattern (a gain and a phase per channel, so sine and cosine mix
// differently on every electrode). The background EEG is a set of pink sources (~1/f over
// the SSVEP band) plus a 10 Hz alpha rhythm, mixed into the channels by a fixed matrix, plus
// white sensor noise. A trial of class k is
//   x_c(t) = Σ_h a_h g_{h,c} sin(2π h f_k (t − L) + h φ + θ_h + ψ_{h,c}) [t ≥ L] + noise_c(t),
// a_h = harmonic_decay^(h−1), latency L, then pre-processed like the pipeline (zero-phase
// 6–90 Hz band-pass of a longer stretch, cropped). Phase-locked stimulation: φ = φ_k, the
// same at every onset of class k up to a small jitter. Free-running stimulation (LEDs that
// flicker on their own, as in the real data set): φ uniform in [0, 2π) per trial.
// ---------------------------------------------------------------------------------------
struct SsvepSpec {
  std::vector<double> freqs_hz{13.0, 17.0, 21.0};
  int n_channels = 8;
  int n_signal_harmonics = 4;
  double harmonic_decay = 0.7;
  double latency_s = 0.14;
  double window_start_s = 0.15;    // windows start this long after the onset (≥ latency)
  bool phase_locked = true;
  double phase_jitter_rad = 0.15;  // phase-locked only: trial-to-trial jitter (sd)
  double ssvep_amp = 1.0;
  double pink_amp = 18.0;   // per pink source
  double alpha_amp = 12.0;  // the alpha source
  double white_amp = 1.8;   // per channel
};

SsvepSpec clean_spec() {
  SsvepSpec s;
  s.pink_amp = s.alpha_amp = s.white_amp = 0.0;
  return s;
}

class SsvepGenerator {
public:
  SsvepGenerator(SsvepSpec spec, unsigned subject_seed) : spec_(std::move(spec)) {
    std::mt19937_64 rng(subject_seed);
    std::normal_distribution<double> gauss(0.0, 1.0);
    std::uniform_real_distribution<double> unif(0.0, 2.0 * kPi);
    const int nc = spec_.n_channels, nh = spec_.n_signal_harmonics;
    gain_.resize(nh, nc);
    phase_.resize(nh, nc);
    for (int h = 0; h < nh; ++h)
      for (int c = 0; c < nc; ++c) {
        gain_(h, c) = 0.4 + std::abs(gauss(rng));  // every channel sees some SSVEP
        phase_(h, c) = 0.6 * gauss(rng);           // propagation phase shifts
      }
    harmonic_phase_.resize(nh);
    for (int h = 0; h < nh; ++h) harmonic_phase_(h) = unif(rng);
    for (std::size_t k = 0; k < spec_.freqs_hz.size(); ++k) class_phase_.push_back(unif(rng));
    noise_mix_.resize(nc, nc + 1);  // nc pink sources + the alpha source
    for (Eigen::Index i = 0; i < noise_mix_.size(); ++i) noise_mix_(i) = gauss(rng);
  }

  int n_classes() const { return static_cast<int>(spec_.freqs_hz.size()); }
  const SsvepSpec& spec() const { return spec_; }

  // (n_channels, n_samples), pre-processed, drawn from `rng`.
  Eigen::MatrixXd trial(int cls, int n_samples, std::mt19937_64& rng) const {
    const Eigen::MatrixXd raw = raw_trial(cls, n_samples + 2 * kPad, -kPad, rng);
    return reach::core::sosfiltfilt(preprocess_, raw).middleCols(kPad, n_samples);
  }

private:
  // Not pre-processed; sample n is at window_start_s + (n + offset) / srate.
  Eigen::MatrixXd raw_trial(int cls, int n_samples, int offset, std::mt19937_64& rng) const {
    std::normal_distribution<double> gauss(0.0, 1.0);
    std::uniform_real_distribution<double> unif(0.0, 2.0 * kPi);
    const int nc = spec_.n_channels;
    const double f = spec_.freqs_hz[static_cast<std::size_t>(cls)];
    const double phi = spec_.phase_locked
                           ? class_phase_[static_cast<std::size_t>(cls)] + spec_.phase_jitter_rad * gauss(rng)
                           : unif(rng);
    Eigen::MatrixXd x = Eigen::MatrixXd::Zero(nc, n_samples);
    for (int n = 0; n < n_samples; ++n) {
      const double t = spec_.window_start_s + (n + offset) / kSrate;
      if (t < spec_.latency_s) continue;
      double amp = spec_.ssvep_amp;
      for (int h = 1; h <= spec_.n_signal_harmonics; ++h, amp *= spec_.harmonic_decay) {
        const double arg = 2.0 * kPi * h * f * (t - spec_.latency_s) + h * phi + harmonic_phase_(h - 1);
        for (int c = 0; c < nc; ++c) x(c, n) += amp * gain_(h - 1, c) * std::sin(arg + phase_(h - 1, c));
      }
    }
    return x + noise(n_samples, rng);
  }

  // Pink sources: a sum of three unit-variance AR(1) processes whose corners spread over the
  // band (~1/f from a few Hz to ~90 Hz); alpha: an AR(2) resonator at 10 Hz; a burn-in puts
  // both in steady state.
  Eigen::MatrixXd noise(int n_samples, std::mt19937_64& rng) const {
    std::normal_distribution<double> gauss(0.0, 1.0);
    constexpr int kBurn = 256;
    const int total = n_samples + kBurn;
    const auto n_pink = noise_mix_.cols() - 1;
    Eigen::MatrixXd src = Eigen::MatrixXd::Zero(noise_mix_.cols(), total);
    constexpr double kPoles[3] = {0.99, 0.9, 0.5};
    for (Eigen::Index s = 0; s < n_pink; ++s) {
      double state[3] = {0, 0, 0};
      for (int n = 0; n < total; ++n) {
        double v = 0;
        for (int j = 0; j < 3; ++j) {
          state[j] = kPoles[j] * state[j] + std::sqrt(1.0 - kPoles[j] * kPoles[j]) * gauss(rng);
          v += state[j];
        }
        src(s, n) = spec_.pink_amp * v / std::sqrt(3.0);
      }
    }
    const double r = 0.98, w = 2.0 * kPi * 10.0 / kSrate;
    const double a1 = 2.0 * r * std::cos(w), a2 = -r * r;
    const double var = (1.0 - a2) / ((1.0 + a2) * ((1.0 - a2) * (1.0 - a2) - a1 * a1));  // of the AR(2)
    double y1 = 0, y2 = 0;
    for (int n = 0; n < total; ++n) {
      const double y = a1 * y1 + a2 * y2 + gauss(rng);
      y2 = y1, y1 = y;
      src(n_pink, n) = spec_.alpha_amp * y / std::sqrt(var);
    }
    Eigen::MatrixXd x = noise_mix_ * src.rightCols(n_samples) / std::sqrt(static_cast<double>(n_pink));
    for (Eigen::Index i = 0; i < x.size(); ++i) x(i) += spec_.white_amp * gauss(rng);
    return x;
  }

  static constexpr int kPad = 128;  // context on each side for the pre-processing filter
  SsvepSpec spec_;
  reach::core::Sos preprocess_ = reach::core::butter_bandpass(4, 6.0, 90.0, kSrate);
  Eigen::MatrixXd gain_, phase_;
  Eigen::VectorXd harmonic_phase_;
  std::vector<double> class_phase_;
  Eigen::MatrixXd noise_mix_;
};

struct TrialSet {
  std::vector<Eigen::MatrixXd> trials;
  std::vector<int> labels;
};

// `per_class` trials of every class, interleaved (0, 1, 2, 0, 1, 2, …).
TrialSet make_set(const SsvepGenerator& gen, int per_class, int n_samples, std::mt19937_64& rng) {
  TrialSet s;
  for (int i = 0; i < per_class; ++i)
    for (int k = 0; k < gen.n_classes(); ++k) {
      s.trials.push_back(gen.trial(k, n_samples, rng));
      s.labels.push_back(k);
    }
  return s;
}

std::vector<int> correct(const Decoder& d, const TrialSet& test) {
  std::vector<int> hit;
  for (std::size_t i = 0; i < test.trials.size(); ++i) hit.push_back(d.predict(test.trials[i]) == test.labels[i]);
  return hit;
}

double mean(const std::vector<int>& v) {
  double s = 0;
  for (int x : v) s += x;
  return s / static_cast<double>(v.size());
}

// Standard error of mean(a) − mean(b) for paired per-trial outcomes.
double paired_se(const std::vector<int>& a, const std::vector<int>& b) {
  double m = 0, m2 = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double d = a[i] - b[i];
    m += d, m2 += d * d;
  }
  const auto n = static_cast<double>(a.size());
  m /= n, m2 /= n;
  return std::sqrt(std::max(0.0, m2 - m * m) / n);
}

void append(std::vector<int>& to, const std::vector<int>& from) { to.insert(to.end(), from.begin(), from.end()); }

CcaParams cca_params(const std::vector<double>& freqs, int n_harmonics = 5) { return {freqs, n_harmonics, kSrate}; }

int samples(double seconds) { return static_cast<int>(std::lround(seconds * kSrate)); }

// Per-trial outcomes of the decoders over several seeded subjects, each fitted on its own
// training set and tested on held-out trials of the same subject.
struct Outcomes {
  std::vector<int> cca, fbcca, trca, etrca, fb_etrca;
};

struct Protocol {
  SsvepSpec spec;
  double window_s = 0.5;
  int train_per_class = 6;
  int test_per_class = 40;
  int n_subjects = 3;
  bool with_fbcca = false;
  bool with_trca = true;
  bool with_fb_etrca = false;
};

Outcomes run(const Protocol& p, unsigned seed) {
  Outcomes o;
  for (int subj = 0; subj < p.n_subjects; ++subj) {
    const SsvepGenerator gen(p.spec, seed + 1000u * static_cast<unsigned>(subj));
    std::mt19937_64 rng(seed + 1000u * static_cast<unsigned>(subj) + 1u);
    const TrialSet test = make_set(gen, p.test_per_class, samples(p.window_s), rng);
    CcaDecoder cca(cca_params(p.spec.freqs_hz));
    append(o.cca, correct(cca, test));
    if (p.with_fbcca) append(o.fbcca, correct(*reach::core::make_fbcca(cca_params(p.spec.freqs_hz)), test));
    if (!p.with_trca && !p.with_fb_etrca) continue;
    const TrialSet train = make_set(gen, p.train_per_class, samples(p.window_s), rng);
    if (p.with_trca) {
      TrcaDecoder trca({gen.n_classes(), false}), etrca({gen.n_classes(), true});
      trca.fit(train.trials, train.labels);
      etrca.fit(train.trials, train.labels);
      append(o.trca, correct(trca, test));
      append(o.etrca, correct(etrca, test));
    }
    if (p.with_fb_etrca) {
      auto fb = reach::core::make_fb_trca(gen.n_classes(), true, kSrate);
      fb->fit(train.trials, train.labels);
      append(o.fb_etrca, correct(*fb, test));
    }
  }
  return o;
}

// Runs `f`, expecting reach::InvalidArgument about parameter `param`.
void expect_invalid(const std::function<void()>& f, const std::string& param) {
  try {
    f();
    ADD_FAILURE() << "no InvalidArgument thrown (expected one about " << param << ")";
  } catch (const reach::InvalidArgument& e) {
    EXPECT_EQ(e.param(), param) << e.what();
    EXPECT_EQ(e.code(), "core.invalid_argument");
  }
}

// Runs `f`, expecting reach::Error with `code`.
void expect_error_code(const std::function<void()>& f, const std::string& code) {
  try {
    f();
    ADD_FAILURE() << "no reach::Error thrown (expected " << code << ")";
  } catch (const reach::Error& e) {
    EXPECT_EQ(e.code(), code) << e.what();
  }
}

// A small phase-locked training set (3 classes, 8 channels) for the contract tests.
TrialSet small_training_set(int per_class = 4, double window_s = 0.5, unsigned seed = 5u) {
  const SsvepGenerator gen(SsvepSpec{}, seed);
  std::mt19937_64 rng(seed + 1u);
  return make_set(gen, per_class, samples(window_s), rng);
}

// ================================= CCA =================================================

TEST(DecoderCca, CleanSsvep_ArgmaxIsTheStimulusClass) {
  SsvepSpec spec = clean_spec();
  spec.phase_locked = false;  // any phase: CCA fits sine and cosine
  const SsvepGenerator gen(spec, 11u);
  std::mt19937_64 rng(12u);
  const TrialSet set = make_set(gen, 10, samples(1.0), rng);
  CcaDecoder cca(cca_params(spec.freqs_hz));
  EXPECT_FALSE(cca.needs_training());
  EXPECT_EQ(cca.name(), "cca");
  for (std::size_t i = 0; i < set.trials.size(); ++i) {
    const Eigen::VectorXd s = cca.scores(set.trials[i]);
    EXPECT_EQ(cca.predict(set.trials[i]), set.labels[i]);
    // A noiseless SSVEP is (nearly) in the span of its own references.
    EXPECT_GT(s(set.labels[i]), 0.99) << s.transpose();
  }
}

TEST(DecoderCca, Scores_AreCorrelationsInUnitInterval) {
  const SsvepGenerator gen(SsvepSpec{}, 13u);
  std::mt19937_64 rng(14u);
  const TrialSet set = make_set(gen, 10, samples(0.5), rng);
  CcaDecoder cca(cca_params(gen.spec().freqs_hz));
  for (const auto& t : set.trials) {
    const Eigen::VectorXd s = cca.scores(t);
    ASSERT_EQ(s.size(), 3);
    EXPECT_GE(s.minCoeff(), 0.0);
    EXPECT_LE(s.maxCoeff(), 1.0);
    // The score is the largest canonical correlation with the class references.
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(s(k),
                  reach::core::cca_correlation(
                      t, reach::core::cca_reference(gen.spec().freqs_hz[static_cast<std::size_t>(k)], 5,
                                                    static_cast<int>(t.cols()), kSrate)),
                  1e-9);
  }
}

// ============================== Filter bank ============================================

TEST(FilterBank, BandsAndWeights_FollowChen2015) {
  const FilterBank bank(FilterBankParams{}, kSrate);
  ASSERT_EQ(bank.size(), 5);
  for (int k = 1; k <= 5; ++k) {
    const auto i = static_cast<std::size_t>(k - 1);
    EXPECT_DOUBLE_EQ(bank.bands_hz()[i].first, 8.0 * k);
    EXPECT_DOUBLE_EQ(bank.bands_hz()[i].second, 88.0);
    EXPECT_DOUBLE_EQ(bank.weights()[i], std::pow(k, -1.25) + 0.25);
  }
  EXPECT_DOUBLE_EQ(bank.weights()[0], 1.25);
  // Weights decrease with k: the low sub-bands (fundamentals) count most.
  for (std::size_t i = 1; i < bank.weights().size(); ++i) EXPECT_LT(bank.weights()[i], bank.weights()[i - 1]);
  // Each sub-band is a Butterworth band-pass: −3 dB at both edges, unit gain at the centre,
  // and filtfilt squares the magnitude (checked on a window in FilterBank.Apply_IsZeroPhase).
  for (int k = 0; k < bank.size(); ++k) {
    const double lo = bank.bands_hz()[static_cast<std::size_t>(k)].first;
    const auto sos = reach::core::butter_bandpass(4, lo, 88.0, kSrate);
    EXPECT_NEAR(std::abs(reach::core::frequency_response(sos, lo, kSrate)), std::sqrt(0.5), 1e-9);
    EXPECT_NEAR(std::abs(reach::core::frequency_response(sos, 88.0, kSrate)), std::sqrt(0.5), 1e-9);
    EXPECT_LT(std::abs(reach::core::frequency_response(sos, lo / 2.0, kSrate)), 0.1);
  }
}

TEST(FilterBank, LowRate_ClampsUpperEdgeAndRejectsEmptySubbands) {
  const FilterBank bank(FilterBankParams{}, 128.0);
  for (const auto& [lo, hi] : bank.bands_hz()) EXPECT_DOUBLE_EQ(hi, 0.45 * 128.0);
  FilterBankParams too_many;
  too_many.n_subbands = 8;  // 8 · 8 Hz = 64 Hz ≥ 57.6 Hz
  expect_invalid([&] { FilterBank b(too_many, 128.0); }, "n_subbands");
  FilterBankParams none;
  none.n_subbands = 0;
  expect_invalid([&] { FilterBank b(none, kSrate); }, "n_subbands");
}

TEST(FilterBank, Apply_IsZeroPhase) {
  const FilterBank bank(FilterBankParams{}, kSrate);
  const int n = 513, c = n / 2;
  // (a) The response to a centred impulse is symmetric: zero phase, no delay.
  Eigen::MatrixXd impulse = Eigen::MatrixXd::Zero(2, n);
  impulse(0, c) = 1.0;
  impulse(1, c) = -3.0;
  for (int k = 0; k < bank.size(); ++k) {
    const Eigen::MatrixXd y = bank.apply(k, impulse);
    ASSERT_EQ(y.rows(), 2);
    ASSERT_EQ(y.cols(), n);
    Eigen::Index peak = 0;
    y.row(0).cwiseAbs().maxCoeff(&peak);
    EXPECT_EQ(peak, c) << "sub-band " << k;
    for (int m = 1; m < 200; ++m) {
      EXPECT_NEAR(y(0, c + m), y(0, c - m), 1e-9) << "sub-band " << k << ", lag " << m;
      EXPECT_NEAR(y(1, c + m), -3.0 * y(0, c + m), 1e-9);  // channels filtered independently
    }
  }
  // (b) A sinusoid comes out in phase, scaled by |H(f)|² (forward and backward passes),
  // away from the edges; a causal pass of the same filter shifts it.
  const auto sos = reach::core::butter_bandpass(4, 8.0, 88.0, kSrate);
  for (double f : {10.0, 21.0, 45.0, 80.0}) {
    Eigen::MatrixXd x(1, n);
    for (int i = 0; i < n; ++i) x(0, i) = std::sin(2.0 * kPi * f * i / kSrate + 0.7);
    const double g = std::norm(reach::core::frequency_response(sos, f, kSrate));
    const Eigen::MatrixXd y = bank.apply(0, x);
    const Eigen::MatrixXd causal = reach::core::sosfilt(sos, x);
    double err = 0, causal_err = 0;
    for (int i = 160; i < n - 160; ++i) {
      err = std::max(err, std::abs(y(0, i) - g * x(0, i)));
      causal_err = std::max(causal_err, std::abs(causal(0, i) - std::sqrt(g) * x(0, i)));
    }
    EXPECT_LT(err, 1e-3) << f << " Hz";
    EXPECT_GT(causal_err, 0.1) << f << " Hz";
  }
}

// ================================= FBCCA ===============================================

TEST(Fbcca, Scores_AreWeightedSumOfSquaredSubbandCorrelations) {
  const TrialSet set = small_training_set(1);
  const auto fb = reach::core::make_fbcca(cca_params({13.0, 17.0, 21.0}));
  EXPECT_EQ(fb->name(), "fb-cca");
  EXPECT_FALSE(fb->needs_training());
  CcaDecoder cca(cca_params({13.0, 17.0, 21.0}));
  for (const auto& t : set.trials) {
    Eigen::VectorXd expected = Eigen::VectorXd::Zero(3);
    for (int k = 0; k < fb->bank().size(); ++k)
      expected += fb->bank().weights()[static_cast<std::size_t>(k)] *
                  cca.scores(fb->bank().apply(k, t)).array().square().matrix();
    EXPECT_LT((fb->scores(t) - expected).cwiseAbs().maxCoeff(), 1e-12);
  }
}

// Chen et al. report FBCCA ≥ CCA because the harmonics, weak against a 1/f background in
// the broad band, carry information in the upper sub-bands. The margin is two standard errors
// of the paired difference over the trials scored, so a tie cannot fail by chance.
void expect_fbcca_at_least_cca(const Protocol& p, unsigned seed, const char* what) {
  const Outcomes o = run(p, seed);
  const double a_cca = mean(o.cca), a_fb = mean(o.fbcca), se = paired_se(o.fbcca, o.cca);
  std::printf("[ %s, %.2f s windows, %d subjects, %zu trials ] CCA %.3f  FBCCA %.3f  (paired SE %.3f)\n", what,
              p.window_s, p.n_subjects, o.cca.size(), a_cca, a_fb, se);
  EXPECT_GE(a_fb, a_cca - 2.0 * se);
}

TEST(Fbcca, NoisySsvep_AtLeastAsAccurateAsCca) {
  Protocol p;
  p.with_fbcca = true;
  p.with_trca = false;
  p.spec.phase_locked = false;  // no training: the phase does not matter
  p.test_per_class = 50;
  p.spec.freqs_hz = {8.0, 10.0, 12.0, 15.0};  // Chen's benchmark range, all fundamentals in sub-band 1
  p.window_s = 0.5;
  expect_fbcca_at_least_cca(p, 300u, "4 classes 8-15 Hz");
  p.spec.freqs_hz = {13.0, 17.0, 21.0};  // the LED data set's stimuli
  p.window_s = 0.25;
  expect_fbcca_at_least_cca(p, 400u, "3 classes 13/17/21 Hz");
}

// ============================ TRCA / eTRCA: the method =================================

TEST(Trca, SpatialFilter_IsTopGeneralisedEigenvectorOfNakanishiMatrices) {
  const TrialSet set = small_training_set(5);
  TrcaDecoder trca({3, false});
  trca.fit(set.trials, set.labels);
  const Eigen::MatrixXd& w = trca.spatial_filters();
  ASSERT_EQ(w.rows(), 8);
  ASSERT_EQ(w.cols(), 3);
  for (int k = 0; k < 3; ++k) {
    // S = Σ_{i≠j} X̃_i X̃_jᵀ over centred trials; Q = covariance of the concatenated trials.
    std::vector<Eigen::MatrixXd> xs;
    for (std::size_t i = 0; i < set.trials.size(); ++i)
      if (set.labels[i] == k) xs.push_back(set.trials[i].colwise() - set.trials[i].rowwise().mean());
    Eigen::MatrixXd s = Eigen::MatrixXd::Zero(8, 8);
    for (std::size_t i = 0; i < xs.size(); ++i)
      for (std::size_t j = 0; j < xs.size(); ++j)
        if (i != j) s += xs[i] * xs[j].transpose();
    Eigen::MatrixXd cat(8, 0);
    for (std::size_t i = 0; i < set.trials.size(); ++i)
      if (set.labels[i] == k) {
        cat.conservativeResize(Eigen::NoChange, cat.cols() + set.trials[i].cols());
        cat.rightCols(set.trials[i].cols()) = set.trials[i];
      }
    const Eigen::MatrixXd cc = cat.colwise() - cat.rowwise().mean();
    const Eigen::MatrixXd q = cc * cc.transpose() / static_cast<double>(cat.cols() - 1);
    Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> ref(s, q);
    const double lmax = ref.eigenvalues()(7);
    const Eigen::VectorXd wk = w.col(k);
    // S w = λ_max Q w, and wᵀ Q w = 1: the filtered training trials have unit variance.
    EXPECT_LT((s * wk - lmax * q * wk).norm(), 1e-8 * (s * wk).norm()) << "class " << k;
    EXPECT_NEAR(wk.dot(q * wk), 1.0, 1e-9);
    EXPECT_GT(lmax, ref.eigenvalues()(6));  // a well-separated top component here
    // The sign convention: the largest-magnitude weight is positive.
    Eigen::Index imax = 0;
    wk.cwiseAbs().maxCoeff(&imax);
    EXPECT_GT(wk(imax), 0.0);
  }
}

TEST(Trca, Templates_AreClassTrialMeans) {
  const TrialSet set = small_training_set(3);
  TrcaDecoder trca({3, false});
  trca.fit(set.trials, set.labels);
  ASSERT_EQ(trca.templates().size(), 3u);
  for (int k = 0; k < 3; ++k) {
    Eigen::MatrixXd m = Eigen::MatrixXd::Zero(8, set.trials[0].cols());
    for (std::size_t i = 0; i < set.trials.size(); ++i)
      if (set.labels[i] == k) m += set.trials[i] / 3.0;
    EXPECT_LT((trca.templates()[static_cast<std::size_t>(k)] - m).cwiseAbs().maxCoeff(), 1e-12);
  }
}

double pearson(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {  // of the centred rows, concatenated
  const Eigen::MatrixXd x = a.colwise() - a.rowwise().mean(), y = b.colwise() - b.rowwise().mean();
  return x.cwiseProduct(y).sum() / (x.norm() * y.norm());
}

TEST(Etrca, Scores_CorrelateAllClassFiltersAppliedToWindowAndTemplate) {
  const TrialSet set = small_training_set(4);
  const TrialSet test = small_training_set(1, 0.5, 77u);
  TrcaDecoder trca({3, false}), etrca({3, true});
  trca.fit(set.trials, set.labels);
  etrca.fit(set.trials, set.labels);
  EXPECT_EQ(trca.name(), "trca");
  EXPECT_EQ(etrca.name(), "etrca");
  EXPECT_TRUE(etrca.needs_training());
  // Both fits find the same per-class filters; the ensemble only stacks them.
  EXPECT_LT((trca.spatial_filters() - etrca.spatial_filters()).cwiseAbs().maxCoeff(), 1e-12);
  const Eigen::MatrixXd& w = etrca.spatial_filters();
  for (const auto& x : test.trials) {
    const Eigen::VectorXd se = etrca.scores(x), st = trca.scores(x);
    for (int k = 0; k < 3; ++k) {
      const auto& t = etrca.templates()[static_cast<std::size_t>(k)];
      EXPECT_NEAR(se(k), pearson(w.transpose() * x, w.transpose() * t), 1e-12);
      EXPECT_NEAR(st(k), pearson(w.col(k).transpose() * x, w.col(k).transpose() * t), 1e-12);
    }
    EXPECT_LE(se.cwiseAbs().maxCoeff(), 1.0);
    EXPECT_LE(st.cwiseAbs().maxCoeff(), 1.0);
  }
}

TEST(Etrca, Score_DoesNotDependOnTheSignOfAFilterNorOnChannelOffsets) {
  const TrialSet set = small_training_set(4);
  TrcaDecoder etrca({3, true});
  etrca.fit(set.trials, set.labels);
  // A DC offset per channel, in training and test alike, changes nothing.
  TrialSet shifted = set;
  Eigen::VectorXd offset(8);
  for (int c = 0; c < 8; ++c) offset(c) = 50.0 * (c - 3.5);
  for (auto& t : shifted.trials) t.colwise() += offset;
  TrcaDecoder etrca_shifted({3, true});
  etrca_shifted.fit(shifted.trials, shifted.labels);
  for (std::size_t i = 0; i < set.trials.size(); ++i)
    EXPECT_LT((etrca.scores(set.trials[i]) - etrca_shifted.scores(shifted.trials[i])).cwiseAbs().maxCoeff(), 1e-9);
}

// ===================== TRCA / eTRCA: when they apply ===================================

// Phase-locked stimulation, few training trials, short windows: the regime TRCA was made for.
// Subjects differ a lot (spatial patterns, noise mixing), so the accuracies pool 8 seeded
// subjects, each with its own 8 training trials per class and 25 held-out trials per class.
TEST(Trca, PhaseLockedShortWindows_BeatsCcaOnHeldOutTrials) {
  for (double win : {0.25, 0.5}) {
    Protocol p;
    p.window_s = win;
    p.n_subjects = 8;
    p.train_per_class = 8;
    p.test_per_class = 25;
    const Outcomes o = run(p, 500u);
    const double a_cca = mean(o.cca), a_trca = mean(o.trca), a_etrca = mean(o.etrca);
    const double se_t = paired_se(o.trca, o.cca), se_e = paired_se(o.etrca, o.cca), se_et = paired_se(o.etrca, o.trca);
    std::printf("[ phase-locked, %.2f s, %d subjects x %d train/class, %zu held-out ] CCA %.3f  TRCA %.3f  eTRCA %.3f"
                "  (paired SE vs CCA %.3f / %.3f)\n",
                win, p.n_subjects, p.train_per_class, o.cca.size(), a_cca, a_trca, a_etrca, se_t, se_e);
    if (win < 0.3) {
      // CCA is far from its ceiling: both must win by 0.1, several standard errors.
      EXPECT_GT(a_trca, a_cca + 0.1);
      EXPECT_GT(a_etrca, a_cca + 0.1);
    }
    // At every window: the gain over CCA is more than 3 paired standard errors.
    EXPECT_GT(a_trca - a_cca, 3.0 * se_t) << "window " << win << " s";
    EXPECT_GT(a_etrca - a_cca, 3.0 * se_e) << "window " << win << " s";
    EXPECT_GE(a_etrca, a_trca - 0.02) << "paired SE " << se_et;
  }
}

// Free-running stimulation (a random phase per trial, as with the free-flickering LEDs of the
// real data set): the class templates average out and (e)TRCA falls to chance, while CCA,
// which fits any phase, does not care. This is when TRCA does NOT apply.
TEST(Etrca, FreeRunningStimulation_FallsToChanceWhileCcaDoesNot) {
  Protocol p;
  p.spec.phase_locked = false;
  p.window_s = 0.5;
  p.n_subjects = 8;
  p.train_per_class = 8;
  p.test_per_class = 15;
  const Outcomes o = run(p, 600u);
  const double a_cca = mean(o.cca), a_trca = mean(o.trca), a_etrca = mean(o.etrca);
  std::printf("[ free-running, %.2f s, %d subjects x %d train/class, %zu held-out ] CCA %.3f  TRCA %.3f  eTRCA %.3f"
              " (chance 0.333)\n",
              p.window_s, p.n_subjects, p.train_per_class, o.cca.size(), a_cca, a_trca, a_etrca);
  // Chance is 1/3; with 360 trials its standard error is 0.025.
  EXPECT_NEAR(a_etrca, 1.0 / 3.0, 0.1);
  EXPECT_NEAR(a_trca, 1.0 / 3.0, 0.1);
  EXPECT_LT(a_etrca, a_cca - 0.2);
  EXPECT_GT(a_cca, 0.55);
}

// ================================ FB-TRCA ==============================================

TEST(TrcaFilterBank, PhaseLocked_WorksEndToEnd) {
  Protocol p;
  p.window_s = 0.25;
  p.with_trca = false;
  p.with_fb_etrca = true;
  const Outcomes o = run(p, 700u);
  std::printf("[ phase-locked, %.2f s, %d subjects x %d train/class, %zu held-out ] CCA %.3f  FB-eTRCA %.3f\n",
              p.window_s, p.n_subjects, p.train_per_class, o.cca.size(), mean(o.cca), mean(o.fb_etrca));
  EXPECT_GT(mean(o.fb_etrca), mean(o.cca) + 0.1);
}

TEST(TrcaFilterBank, Scores_AreWeightedSumOfUnsquaredSubbandTrcaScores) {
  const TrialSet set = small_training_set(4);
  const TrialSet test = small_training_set(1, 0.5, 78u);
  for (bool ensemble : {false, true}) {
    auto fb = reach::core::make_fb_trca(3, ensemble, kSrate);
    EXPECT_EQ(fb->name(), ensemble ? "fb-etrca" : "fb-trca");
    EXPECT_TRUE(fb->needs_training());
    EXPECT_EQ(fb->n_classes(), 3);
    fb->fit(set.trials, set.labels);
    const FilterBank bank(reach::core::fb_trca_bank(), kSrate);
    std::vector<TrcaDecoder> subs;
    for (int k = 0; k < bank.size(); ++k) {
      std::vector<Eigen::MatrixXd> sub;
      for (const auto& t : set.trials) sub.push_back(bank.apply(k, t));
      subs.emplace_back(TrcaParams{3, ensemble});
      subs.back().fit(sub, set.labels);
    }
    for (const auto& x : test.trials) {
      Eigen::VectorXd expected = Eigen::VectorXd::Zero(3);
      for (int k = 0; k < bank.size(); ++k)
        expected += bank.weights()[static_cast<std::size_t>(k)] * subs[static_cast<std::size_t>(k)].scores(bank.apply(k, x));
      EXPECT_LT((fb->scores(x) - expected).cwiseAbs().maxCoeff(), 1e-12);
    }
  }
}

TEST(TrcaFilterBank, InvalidClassCount_IsRejected) {
  expect_invalid([] { (void)reach::core::make_fb_trca(1, true, kSrate); }, "n_classes");
}

// ============================ Degenerate channels ======================================

// A disconnected (flat) and a duplicated electrode add no information: the fit must give the
// decoder of the independent channels alone, not amplify round-off (Q is singular there).
TEST(Trca, FlatOrDuplicatedChannel_FitsAsTheIndependentChannelsAlone) {
  const SsvepGenerator gen(SsvepSpec{}, 800u);
  std::mt19937_64 rng(801u);
  const TrialSet train = make_set(gen, 6, samples(0.5), rng);
  const TrialSet test = make_set(gen, 10, samples(0.5), rng);
  auto first6 = [](TrialSet s) {
    for (auto& t : s.trials) t = t.topRows(6).eval();
    return s;
  };
  for (double residue : {0.0, 1e-12}) {  // exactly, and up to round-off-sized residue
    std::mt19937_64 noise(3u);
    std::normal_distribution<double> gauss(0.0, 1.0);
    // Channel 7 flat, channel 6 a copy of channel 0.
    auto degrade = [&](TrialSet s) {
      for (auto& t : s.trials) {
        for (Eigen::Index i = 0; i < t.cols(); ++i) {
          t(7, i) = residue * gauss(noise);
          t(6, i) = t(0, i) + residue * gauss(noise);
        }
      }
      return s;
    };
    const TrialSet train_d = degrade(train), test_d = degrade(test);
    const TrialSet train_6 = first6(train), test_6 = first6(test);
    for (bool ensemble : {false, true}) {
      TrcaDecoder d({3, ensemble}), ref({3, ensemble});
      ASSERT_NO_THROW(d.fit(train_d.trials, train_d.labels));
      ref.fit(train_6.trials, train_6.labels);
      ASSERT_TRUE(d.spatial_filters().allFinite());
      EXPECT_LT(d.spatial_filters().row(7).cwiseAbs().maxCoeff(), 1e-6);  // no weight on the flat channel
      for (std::size_t i = 0; i < test_d.trials.size(); ++i)
        EXPECT_LT((d.scores(test_d.trials[i]) - ref.scores(test_6.trials[i])).cwiseAbs().maxCoeff(), 1e-6)
            << "residue " << residue << (ensemble ? ", eTRCA" : ", TRCA");
    }
  }
}

TEST(Trca, AllChannelsFlat_ThrowsNumericalError) {
  TrialSet set = small_training_set(2);
  for (auto& t : set.trials) t.setConstant(4.0);
  TrcaDecoder trca({3, false});
  expect_error_code([&] { trca.fit(set.trials, set.labels); }, "core.numerical");
}

// ========================= The estimator contract ======================================

std::vector<std::unique_ptr<Decoder>> trained_decoders() {
  std::vector<std::unique_ptr<Decoder>> d;
  d.push_back(std::make_unique<TrcaDecoder>(TrcaParams{3, false}));
  d.push_back(std::make_unique<TrcaDecoder>(TrcaParams{3, true}));
  d.push_back(reach::core::make_fb_trca(3, false, kSrate));
  d.push_back(reach::core::make_fb_trca(3, true, kSrate));
  return d;
}

TEST(DecoderContract, Fit_RejectsMismatchedSizes) {
  const TrialSet set = small_training_set(3);
  std::vector<int> short_labels(set.labels.begin(), set.labels.end() - 1);
  for (const auto& d : trained_decoders())
    expect_invalid([&] { d->fit(set.trials, short_labels); }, "labels.size");
  CcaDecoder cca(cca_params({13.0, 17.0, 21.0}));
  expect_invalid([&] { cca.fit(set.trials, short_labels); }, "labels.size");
  const auto fbcca = reach::core::make_fbcca(cca_params({13.0, 17.0, 21.0}));
  expect_invalid([&] { fbcca->fit(set.trials, short_labels); }, "labels.size");
}

TEST(DecoderContract, Fit_RejectsLabelsOutOfRange) {
  const TrialSet set = small_training_set(3);
  for (int bad : {-1, 3}) {
    std::vector<int> labels = set.labels;
    labels[4] = bad;
    for (const auto& d : trained_decoders()) expect_invalid([&] { d->fit(set.trials, labels); }, "labels[4]");
    CcaDecoder cca(cca_params({13.0, 17.0, 21.0}));
    expect_invalid([&] { cca.fit(set.trials, labels); }, "labels[4]");
  }
}

TEST(DecoderContract, Fit_RejectsTrialsOfMixedShapesOrNonFiniteValues) {
  TrialSet set = small_training_set(3);
  TrialSet shorter = set;
  shorter.trials[2] = shorter.trials[2].leftCols(100).eval();
  TrialSet fewer_channels = set;
  fewer_channels.trials[5] = fewer_channels.trials[5].topRows(7).eval();
  TrialSet nan = set;
  nan.trials[1](3, 10) = std::numeric_limits<double>::quiet_NaN();
  for (const auto& d : trained_decoders()) {
    expect_invalid([&] { d->fit(shorter.trials, shorter.labels); }, "trials[2].shape");
    expect_invalid([&] { d->fit(fewer_channels.trials, fewer_channels.labels); }, "trials[5].shape");
    expect_invalid([&] { d->fit(nan.trials, nan.labels); }, "trials[1]");
  }
  TrialSet empty;
  for (const auto& d : trained_decoders()) expect_invalid([&] { d->fit(empty.trials, empty.labels); }, "trials");
}

TEST(Trca, Fit_NeedsAtLeastTwoTrialsPerClass) {
  TrialSet set = small_training_set(2);
  // Drop one trial of class 1: it keeps a single trial, and Σ_{i≠j} is empty.
  auto it = std::find(set.labels.begin(), set.labels.end(), 1);
  set.trials.erase(set.trials.begin() + (it - set.labels.begin()));
  set.labels.erase(it);
  for (const auto& d : trained_decoders()) expect_invalid([&] { d->fit(set.trials, set.labels); }, "trials of class 1");
  // A class with no trial at all.
  TrialSet two = small_training_set(2);
  std::vector<Eigen::MatrixXd> t;
  std::vector<int> l;
  for (std::size_t i = 0; i < two.trials.size(); ++i)
    if (two.labels[i] != 2) t.push_back(two.trials[i]), l.push_back(two.labels[i]);
  TrcaDecoder trca({3, false});
  expect_invalid([&] { trca.fit(t, l); }, "trials of class 2");
}

TEST(DecoderContract, Constructor_RejectsTooFewClasses) {
  expect_invalid([] { TrcaDecoder d({1, false}); }, "n_classes");
  expect_invalid([] { CcaDecoder d(cca_params({13.0})); }, "frequencies_hz.size");
}

TEST(DecoderContract, ScoresBeforeFit_ThrowNotFitted) {
  const Eigen::MatrixXd window = Eigen::MatrixXd::Random(8, 128);
  for (const auto& d : trained_decoders()) {
    expect_error_code([&] { (void)d->scores(window); }, "core.not_fitted");
    expect_error_code([&] { (void)d->predict(window); }, "core.not_fitted");
  }
}

TEST(DecoderContract, WrongWindowShapeAfterFit_ThrowsInvalidArgument) {
  const TrialSet set = small_training_set(3);  // 8 x 128
  for (const auto& d : trained_decoders()) {
    d->fit(set.trials, set.labels);
    expect_invalid([&] { (void)d->scores(Eigen::MatrixXd::Random(8, 100)); }, "window.shape");
    expect_invalid([&] { (void)d->scores(Eigen::MatrixXd::Random(7, 128)); }, "window.shape");
    EXPECT_NO_THROW((void)d->scores(set.trials[0]));
  }
}

TEST(DecoderContract, Fit_IsDeterministic) {
  const TrialSet set = small_training_set(5);
  const TrialSet test = small_training_set(2, 0.5, 79u);
  auto a = trained_decoders(), b = trained_decoders();
  for (std::size_t i = 0; i < a.size(); ++i) {
    a[i]->fit(set.trials, set.labels);
    b[i]->fit(set.trials, set.labels);
    for (const auto& x : test.trials) {
      const Eigen::VectorXd s1 = a[i]->scores(x);
      EXPECT_EQ(s1, b[i]->scores(x)) << a[i]->name();  // bit-identical
      EXPECT_EQ(s1, a[i]->scores(x)) << a[i]->name();  // scoring has no side effect
    }
    // Re-fitting on the same data gives the same model.
    const Eigen::VectorXd before = a[i]->scores(test.trials[0]);
    a[i]->fit(set.trials, set.labels);
    EXPECT_EQ(before, a[i]->scores(test.trials[0])) << a[i]->name();
  }
}

TEST(DecoderContract, FailedFit_KeepsThePreviousModel) {
  const TrialSet set = small_training_set(4);
  TrialSet bad = small_training_set(4, 0.5, 99u);
  bad.labels.back() = 7;
  for (const auto& d : trained_decoders()) {
    d->fit(set.trials, set.labels);
    const Eigen::VectorXd before = d->scores(set.trials[0]);
    EXPECT_THROW(d->fit(bad.trials, bad.labels), reach::InvalidArgument);
    EXPECT_EQ(before, d->scores(set.trials[0])) << d->name();
  }
  TrialSet flat = set;
  for (auto& t : flat.trials) t.setZero();
  TrcaDecoder trca({3, true});
  trca.fit(set.trials, set.labels);
  const Eigen::VectorXd before = trca.scores(set.trials[0]);
  EXPECT_THROW(trca.fit(flat.trials, flat.labels), reach::NumericalError);
  EXPECT_EQ(before, trca.scores(set.trials[0]));
}

TEST(DecoderContract, Predict_IsTheArgmaxOfScores) {
  const TrialSet set = small_training_set(4);
  for (const auto& d : trained_decoders()) {
    d->fit(set.trials, set.labels);
    for (const auto& x : set.trials) {
      Eigen::Index best = 0;
      d->scores(x).maxCoeff(&best);
      EXPECT_EQ(d->predict(x), static_cast<int>(best));
    }
  }
}

}  // namespace
