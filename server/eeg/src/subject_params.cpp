// One virtual subject's parameters: their ranges, and the cohort drawn around a base subject.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "reach/core/errors.hpp"
#include "reach/eeg/virtual_subject.hpp"

namespace reach::eeg {

const std::vector<std::string>& virtual_channel_names() {
  static const std::vector<std::string> n = {"Pz", "PO3", "POz", "PO4", "PO7",
                                             "O1", "Oz",  "O2",  "PO8"};
  return n;
}

void validate(const SubjectParams& p) {
  require_within("ssvep_uv", p.ssvep_uv, 0.0, 1000.0);
  require_within("n_harmonics", p.n_harmonics, 1, 10);
  require(p.harmonic_phase_rad.size() >= static_cast<std::size_t>(p.n_harmonics),
          "harmonic_phase_rad", std::to_string(p.harmonic_phase_rad.size()) + " phases",
          "at least n_harmonics = " + std::to_string(p.n_harmonics));
  require_within("harmonic_decay", p.harmonic_decay, 0.0, 1.0);
  require_within("brightness_ratio", p.brightness_ratio, 1.0, 10.0);
  require_within("latency_s", p.latency_s, 0.0, 1.0);
  require_within("buildup_s", p.buildup_s, 1e-3, 1.0);
  require_within("peripheral_gain", p.peripheral_gain, 0.0, 1.0);
  require_within("pink_uv", p.pink_uv, 0.0, 1000.0);
  require_within("spatial_corr_cm", p.spatial_corr_cm, 0.1, 100.0);
  require_within("alpha_uv", p.alpha_uv, 0.0, 1000.0);
  require_within("alpha_hz", p.alpha_hz, 1.0, 40.0);
  require_within("alpha_bandwidth_hz", p.alpha_bandwidth_hz, 0.05, 10.0);
  require_within("alpha_modulation", p.alpha_modulation, 0.0, 2.0);
  require_within("ssvep_modulation", p.ssvep_modulation, 0.0, 2.0);
  require_within("ssvep_modulation_hz", p.ssvep_modulation_hz, 1e-3, 10.0);
  require_within("mains_uv", p.mains_uv, 0.0, 1000.0);
  require_within("mains_hz", p.mains_hz, 1.0, 1000.0);
  require_within("sensor_uv", p.sensor_uv, 0.0, 1000.0);
  require_within("blink_rate_hz", p.blink_rate_hz, 0.0, 10.0);
  require_within("blink_uv", p.blink_uv, 0.0, 10000.0);
  require_within("muscle_rate_hz", p.muscle_rate_hz, 0.0, 10.0);
  require_within("muscle_uv", p.muscle_uv, 0.0, 10000.0);
  require_within("lapse_rate_hz", p.lapse_rate_hz, 0.0, 10.0);
  require_within("lapse_duration_s", p.lapse_duration_s, 1e-3, 60.0);
  require_within("lapse_gain", p.lapse_gain, 0.0, 1.0);
  require_within("reaction_time_s", p.reaction_time_s, 0.0, 10.0);
  require_within("gaze_switch_s", p.gaze_switch_s, 0.0, 10.0);
  require_within("near_threshold_px", p.near_threshold_px, 0.0, 10000.0);
}

SubjectParams cohort_subject(std::uint64_t subject_seed, const CohortSpec& spec) {
  validate(spec.base);
  SubjectParams p = spec.base;
  std::uint64_t mix = subject_seed ^ 0xC0407A11C0407A11ull;
  Rng rng(splitmix64(mix));
  // Fixed draw order: adding a field at the end keeps earlier subjects unchanged.
  p.ssvep_uv *= std::exp(spec.ssvep_uv_log_sd * rng.normal());
  p.brightness_ratio = std::max(1.02, p.brightness_ratio + spec.brightness_ratio_sd * rng.normal());
  p.alpha_uv *= std::exp(spec.alpha_uv_log_sd * rng.normal());
  p.alpha_hz = std::clamp(p.alpha_hz + spec.alpha_hz_sd * rng.normal(), 8.0, 13.0);
  p.lapse_rate_hz *= std::exp(spec.lapse_rate_log_sd * rng.normal());
  p.harmonic_decay = std::clamp(p.harmonic_decay + spec.harmonic_decay_sd * rng.normal(), 0.2, 0.9);
  p.harmonic_phase_rad.assign(static_cast<std::size_t>(p.n_harmonics), 0.0);
  for (auto& ph : p.harmonic_phase_rad) ph = rng.uniform(0.0, 2.0 * std::numbers::pi);
  for (int c = 0; c < kChannels; ++c) {
    p.ssvep_weight[c] *= std::max(0.1, 1.0 + spec.weight_jitter * rng.normal());
    p.ssvep_phase_rad[c] += spec.channel_phase_sd_rad * rng.normal();
    p.alpha_weight[c] *= std::max(0.1, 1.0 + spec.weight_jitter * rng.normal());
    p.mains_weight[c] *= std::max(0.1, 1.0 + 3.0 * spec.weight_jitter * rng.normal());
  }
  p.reaction_time_s = std::clamp(p.reaction_time_s + spec.reaction_time_sd_s * rng.normal(), 0.15, 1.0);
  p.near_threshold_px = std::clamp(p.near_threshold_px + spec.near_threshold_sd_px * rng.normal(), 30.0, 400.0);
  p.mains_uv *= std::exp(spec.mains_uv_log_sd * rng.normal());
  validate(p);
  return p;
}

VirtualSubjectConfig VirtualSubjectConfig::for_subject(std::uint64_t subject_seed, const CohortSpec& spec) {
  VirtualSubjectConfig c;
  c.subject = cohort_subject(subject_seed, spec);
  std::uint64_t mix = subject_seed ^ 0x5EEDF00D5EEDF00Dull;
  c.noise_seed = splitmix64(mix);
  return c;
}

}  // namespace reach::eeg
