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

namespace {

// Each scalar parameter with its allowed range.
struct Range {
  const char* name;
  double SubjectParams::*member;
  double lo, hi;
};
constexpr Range kRanges[] = {
    {"ssvep_uv", &SubjectParams::ssvep_uv, 0.0, 1000.0},
    {"harmonic_decay", &SubjectParams::harmonic_decay, 0.0, 1.0},
    {"brightness_ratio", &SubjectParams::brightness_ratio, 1.0, 10.0},
    {"latency_s", &SubjectParams::latency_s, 0.0, 1.0},
    {"buildup_s", &SubjectParams::buildup_s, 1e-3, 1.0},
    {"peripheral_gain", &SubjectParams::peripheral_gain, 0.0, 1.0},
    {"pink_uv", &SubjectParams::pink_uv, 0.0, 1000.0},
    {"spatial_corr_cm", &SubjectParams::spatial_corr_cm, 0.1, 100.0},
    {"alpha_uv", &SubjectParams::alpha_uv, 0.0, 1000.0},
    {"alpha_hz", &SubjectParams::alpha_hz, 1.0, 40.0},
    {"alpha_bandwidth_hz", &SubjectParams::alpha_bandwidth_hz, 0.05, 10.0},
    {"alpha_modulation", &SubjectParams::alpha_modulation, 0.0, 2.0},
    {"ssvep_modulation", &SubjectParams::ssvep_modulation, 0.0, 2.0},
    {"ssvep_modulation_hz", &SubjectParams::ssvep_modulation_hz, 1e-3, 10.0},
    {"mains_uv", &SubjectParams::mains_uv, 0.0, 1000.0},
    {"mains_hz", &SubjectParams::mains_hz, 1.0, 1000.0},
    {"sensor_uv", &SubjectParams::sensor_uv, 0.0, 1000.0},
    {"blink_rate_hz", &SubjectParams::blink_rate_hz, 0.0, 10.0},
    {"blink_uv", &SubjectParams::blink_uv, 0.0, 10000.0},
    {"muscle_rate_hz", &SubjectParams::muscle_rate_hz, 0.0, 10.0},
    {"muscle_uv", &SubjectParams::muscle_uv, 0.0, 10000.0},
    {"lapse_rate_hz", &SubjectParams::lapse_rate_hz, 0.0, 10.0},
    {"lapse_duration_s", &SubjectParams::lapse_duration_s, 1e-3, 60.0},
    {"lapse_gain", &SubjectParams::lapse_gain, 0.0, 1.0},
    {"reaction_time_s", &SubjectParams::reaction_time_s, 0.0, 10.0},
    {"gaze_switch_s", &SubjectParams::gaze_switch_s, 0.0, 10.0},
    {"near_threshold_px", &SubjectParams::near_threshold_px, 0.0, 10000.0},
};

}  // namespace

void validate(const SubjectParams& p) {
  require_within("n_harmonics", p.n_harmonics, 1, 10);
  require(p.harmonic_phase_rad.size() >= static_cast<std::size_t>(p.n_harmonics),
          "harmonic_phase_rad", std::to_string(p.harmonic_phase_rad.size()) + " phases",
          "at least n_harmonics = " + std::to_string(p.n_harmonics));
  for (const Range& r : kRanges) require_within(r.name, p.*r.member, r.lo, r.hi);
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
