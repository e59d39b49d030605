// The virtual subject's SSVEP: the cortex follows the fundamental of the luminance it saw (3-stage
// build-up), answers at f and its harmonics with contrast^γ, times a slow log-normal gain.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "subject_model.hpp"

namespace reach::eeg {

using subject_detail::mul;
using subject_detail::polar1;

void VirtualSubject::Impl::init_ssvep() {
  const SubjectParams& sp = cfg.subject;
  // build-up: 3 one-pole stages with time constant buildup_s
  stage_a = std::exp(-1.0 / (sp.buildup_s * fs));
  stage_b = 1.0 - stage_a;
  gamma = std::log(sp.brightness_ratio) / std::log(255.0 / 180.0);
  for (int h = 0; h < sp.n_harmonics; ++h) {
    const double amp = sp.ssvep_uv * std::pow(sp.harmonic_decay, h);
    const Cplx ph = polar1(sp.harmonic_phase_rad[static_cast<std::size_t>(h)]);
    harm_coef.push_back({amp * ph.re, amp * ph.im});
  }
  stims.resize(cfg.stimuli.size());
  for (std::size_t s = 0; s < stims.size(); ++s) {
    const Stimulus& st = cfg.stimuli[s];
    stims[s].rot.init(st.freq_hz, fs);
    stims[s].mean_lum = st.luminance / 2.0;
    int nh = 0;
    while (nh < sp.n_harmonics && (nh + 1) * st.freq_hz < fs / 2.0) ++nh;
    stims[s].n_harm = nh;
  }
  for (int c = 0; c < kChannels; ++c) {
    ssvep_cos[c] = sp.ssvep_weight[c] * std::cos(sp.ssvep_phase_rad[c]);
    ssvep_sin[c] = sp.ssvep_weight[c] * std::sin(sp.ssvep_phase_rad[c]);
  }
  gain_a = std::exp(-2.0 * std::numbers::pi * sp.ssvep_modulation_hz / fs);
  gain_b = std::sqrt(1.0 - gain_a * gain_a);
  gain_s = gain_rng.normal();  // start in the process's stationary distribution
}

void VirtualSubject::Impl::refresh_frame(std::int64_t vsync) {
  cached_vsync = vsync;
  for (std::size_t s = 0; s < stims.size(); ++s)
    stims[s].lum = shown_luminance(cfg.display, cfg.stimuli[s], vsync);
}

VirtualSubject::Impl::Cplx VirtualSubject::Impl::ssvep_response(const Seen& seen) {
  const SubjectParams& sp = cfg.subject;
  Cplx resp{};
  if (!cfg.ssvep) {
    for (auto& st : stims) st.rot.at(n);
    return resp;
  }
  const std::int64_t vs = n >= delay ? static_cast<std::int64_t>(std::floor(
                                           static_cast<double>(n - delay) * cfg.display.refresh_hz / fs))
                                     : -1;
  if (vs >= 0 && vs != cached_vsync) refresh_frame(vs);
  for (std::size_t s = 0; s < stims.size(); ++s) {
    Stim& st = stims[s];
    const double w = seen.attention * (seen.gaze == static_cast<int>(s) ? 1.0 : sp.peripheral_gain);
    const Cplx rot = st.rot.at(n);  // advanced every sample, used or not
    if (w == 0.0 && !st.active) continue;
    const double d = vs >= 0 ? w * (st.lum - st.mean_lum) / 127.5 : 0.0;
    Cplx x{d * rot.re, -d * rot.im};  // demodulate at the nominal frequency
    double wl = vs >= 0 ? w : 0.0;
    for (int k = 0; k < 3; ++k) {
      Cplx& z = st.stage[k];
      z.re = stage_a * z.re + stage_b * x.re;
      z.im = stage_a * z.im + stage_b * x.im;
      x = z;
      st.wstage[k] = stage_a * st.wstage[k] + stage_b * wl;
      wl = st.wstage[k];
    }
    if (w == 0.0 && st.wstage[0] < 1e-12) {
      st.active = false;  // fully decayed: exact zeros, and no more work
      st.stage = {};
      st.wstage = {};
      continue;
    }
    st.active = true;
    const double mag2 = x.re * x.re + x.im * x.im;
    if (mag2 <= 0.0 || wl <= 0.0) continue;
    const double mag = std::sqrt(mag2);
    // Linear in the weight (gaze, attention), contrast^γ in the luminance shown:
    // 2|b| = weight · contrast, so gain = weight · contrast^γ.
    const double gain = 2.0 * mag * std::pow(2.0 * mag / wl, gamma - 1.0);
    // analytic fundamental of the drive, then its harmonics
    const Cplx u = mul(Cplx{x.re / mag, x.im / mag}, rot);
    Cplx uh = u;
    for (int h = 0; h < st.n_harm; ++h) {
      const Cplx c = mul(harm_coef[static_cast<std::size_t>(h)], uh);
      resp.re += gain * c.re;
      resp.im += gain * c.im;
      uh = mul(uh, u);
    }
  }
  if (cfg.drift && sp.ssvep_modulation > 0) {
    // Attention and arousal wax and wane: one slow log-normal gain of every response,
    // E[gain²] = 1 (a bright response varies more in µV than a dim one, as in people).
    gain_s = gain_a * gain_s + gain_b * gain_rng.normal();
    const double m = sp.ssvep_modulation;
    const double gain = std::exp(m * gain_s - m * m);
    resp.re *= gain;
    resp.im *= gain;
  }
  return resp;
}

}  // namespace reach::eeg
