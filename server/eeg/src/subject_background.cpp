// The virtual subject's background: spatially correlated 1/f noise, alpha that waxes and wanes,
// mains, and blinks and muscle bursts at Poisson times.
#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Cholesky>

#include "subject_model.hpp"

namespace reach::eeg {

using subject_detail::kPinkPoleHz;
using subject_detail::kPos;
using subject_detail::mul;

void VirtualSubject::Impl::init_background() {
  const SubjectParams& sp = cfg.subject;
  // 1/f noise: shaping filter, its gain from the impulse response, spatial mixing
  for (int k = 0; k < kPinkSections; ++k) {
    pink_p[k] = std::exp(-2.0 * std::numbers::pi * kPinkPoleHz[k] / fs);
    pink_z[k] = std::exp(-2.0 * std::numbers::pi * std::min(2.0 * kPinkPoleHz[k], 0.45 * fs) / fs);
  }
  {
    std::array<double, 2 * kPinkSections> st{};
    double energy = 0.0;
    for (int i = 0; i < 40000; ++i) energy += sq(pink_step(st, i == 0 ? 1.0 : 0.0));
    pink_scale = sp.pink_uv / std::sqrt(energy);
  }
  Eigen::Matrix<double, kChannels, kChannels> corr;
  for (int i = 0; i < kChannels; ++i)
    for (int j = 0; j < kChannels; ++j)
      corr(i, j) = std::exp(-std::hypot(kPos[i][0] - kPos[j][0], kPos[i][1] - kPos[j][1]) /
                            sp.spatial_corr_cm);
  pink_mix = corr.llt().matrixL();

  // alpha: AR(2) resonator normalised to unit variance, and its slow log-normal envelope
  const double r = std::exp(-std::numbers::pi * sp.alpha_bandwidth_hz / fs);
  const double th = 2.0 * std::numbers::pi * sp.alpha_hz / fs;
  alpha_a1 = 2.0 * r * std::cos(th);
  alpha_a2 = -r * r;
  const double var = (1 + r * r) / ((1 - r * r) * (sq(1 + r * r) - 4 * r * r * sq(std::cos(th))));
  alpha_scale = 1.0 / std::sqrt(var);
  env_a = std::exp(-2.0 * std::numbers::pi * 0.25 / fs);
  env_b = std::sqrt(1.0 - env_a * env_a);

  mains_rot.init(sp.mains_hz, fs);

  if (cfg.artefacts && sp.blink_rate_hz > 0)
    next_blink = std::llround(event_rng.exponential(1.0 / sp.blink_rate_hz) * fs);
  if (cfg.artefacts && sp.muscle_rate_hz > 0)
    next_muscle = std::llround(event_rng.exponential(1.0 / sp.muscle_rate_hz) * fs);
}

double VirtualSubject::Impl::pink_step(std::array<double, 2 * kPinkSections>& st, double x) const {
  for (int k = 0; k < kPinkSections; ++k) {
    // y = x − z·x[−1] + p·y[−1]
    const double y = x - pink_z[k] * st[2 * k] + pink_p[k] * st[2 * k + 1];
    st[2 * k] = x;
    st[2 * k + 1] = y;
    x = y;
  }
  return x;
}

VirtualSubject::Impl::Background VirtualSubject::Impl::background() {
  const SubjectParams& sp = cfg.subject;
  Background bg;
  if (cfg.pink) {
    for (int c = 0; c < kChannels; ++c) bg.pink[c] = pink_step(pink_state[c], noise_rng.normal());
  }
  if (cfg.alpha) {
    const double y = alpha_a1 * alpha_y1 + alpha_a2 * alpha_y2 + noise_rng.normal();
    alpha_y2 = alpha_y1;
    alpha_y1 = y;
    env_s = env_a * env_s + env_b * noise_rng.normal();
    const double m = sp.alpha_modulation;
    bg.alpha = sp.alpha_uv * alpha_scale * y * std::exp(m * env_s - m * m);
  }
  const Cplx mz = mains_rot.at(n);
  if (cfg.mains) {
    const Cplx m3 = mul(mul(mz, mz), mz);
    bg.mains = sp.mains_uv * (mz.im + 0.2 * m3.re);
  }

  if (next_blink >= 0 && n == next_blink) {
    blink_start = n;
    blink_len = std::llround(event_rng.uniform(0.25, 0.4) * fs);
    blink_amp = sp.blink_uv * event_rng.uniform(0.7, 1.3);
    event(n, kBlinkEvent, blink_len, "blink");
    next_blink = n + blink_len + std::llround(event_rng.exponential(1.0 / sp.blink_rate_hz) * fs);
  }
  if (blink_start >= 0 && n < blink_start + blink_len) {
    const double sv = std::sin(std::numbers::pi * static_cast<double>(n - blink_start) /
                               static_cast<double>(blink_len));
    bg.blink = blink_amp * sv * sv;
  }
  if (next_muscle >= 0 && n == next_muscle) {
    muscle_start = n;
    muscle_len = std::llround(event_rng.uniform(0.3, 1.0) * fs);
    event(n, kMuscleEvent, muscle_len, "muscle");
    next_muscle = n + muscle_len + std::llround(event_rng.exponential(1.0 / sp.muscle_rate_hz) * fs);
  }
  bg.muscle_on = muscle_start >= 0 && n < muscle_start + muscle_len;
  if (bg.muscle_on) {
    const double sv = std::sin(std::numbers::pi * static_cast<double>(n - muscle_start) /
                               static_cast<double>(muscle_len));
    bg.muscle_env = sp.muscle_uv * sv * std::numbers::sqrt2;  // unit RMS over the burst
  }
  return bg;
}

}  // namespace reach::eeg
