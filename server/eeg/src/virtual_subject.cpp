// The virtual subject as a Source: one sample at a time from its gaze, attention, SSVEP and
// background (subject_ssvep.cpp, subject_background.cpp), delivered in amplifier blocks.
#include "reach/eeg/virtual_subject.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "reach/core/errors.hpp"
#include "subject_model.hpp"

namespace reach::eeg {

using reach::detail::to_text;

VirtualSubject::Impl::Impl(VirtualSubjectConfig c, std::shared_ptr<GazePolicy> p)
    : cfg(std::move(c)), policy(std::move(p)), fs(cfg.srate_hz),
      lapse_rng(cfg.noise_seed ^ 0x1A95E000ull), noise_rng(cfg.noise_seed),
      event_rng(cfg.noise_seed ^ 0xA27EFAC7ull), gain_rng(cfg.noise_seed ^ 0x55E7A1E5ull) {
  const SubjectParams& sp = cfg.subject;
  delay = std::llround(sp.latency_s * fs);
  history.assign(static_cast<std::size_t>(delay + 1), Seen{});
  init_ssvep();
  init_background();
  if (cfg.lapses && sp.lapse_rate_hz > 0)
    next_lapse = std::llround(lapse_rng.exponential(1.0 / sp.lapse_rate_hz) * fs);
}

void VirtualSubject::Impl::event(std::int64_t sample, int code, std::int64_t dur, std::string label) {
  pending_events.push_back(Event{sample, code, dur, std::move(label)});
}

VirtualSubject::Impl::Seen VirtualSubject::Impl::attend() {
  const SubjectParams& sp = cfg.subject;
  const double t = static_cast<double>(n) / fs;
  const int g = policy ? policy->gaze(t) : kNoGaze;
  if (g != last_gaze || !gaze_reported) {
    if (gaze_reported || g != kNoGaze)
      event(n, g == kNoGaze ? kGazeNoneEvent : kGazeEventBase + g, 0,
            g == kNoGaze ? "gaze:none" : "gaze:" + cfg.stimuli[static_cast<std::size_t>(g)].name);
    gaze_reported = true;
    last_gaze = g;
  }
  if (next_lapse >= 0 && n == next_lapse) {
    const auto len = std::max<std::int64_t>(1, std::llround(sp.lapse_duration_s * fs));
    lapse_end = n + len;
    event(n, kLapseEvent, len, "lapse");
    next_lapse = lapse_end + std::llround(lapse_rng.exponential(1.0 / sp.lapse_rate_hz) * fs);
  }
  const double attention = n < lapse_end ? sp.lapse_gain : 1.0;
  const std::size_t hsize = history.size();
  history[static_cast<std::size_t>(n) % hsize] = Seen{g, attention};
  return n >= delay ? history[static_cast<std::size_t>(n - delay) % hsize] : Seen{};
}

void VirtualSubject::Impl::step(float* out) {
  const SubjectParams& sp = cfg.subject;
  const Seen seen = attend();
  const Cplx resp = ssvep_response(seen);
  const Background bg = background();
  for (int c = 0; c < kChannels; ++c) {
    double v = ssvep_cos[c] * resp.re - ssvep_sin[c] * resp.im;
    if (cfg.pink) {
      double p = 0.0;
      for (int j = 0; j <= c; ++j) p += pink_mix(c, j) * bg.pink[j];
      v += pink_scale * p;
    }
    v += sp.alpha_weight[c] * bg.alpha;
    v += sp.mains_weight[c] * bg.mains;
    if (cfg.sensor) v += sp.sensor_uv * noise_rng.normal();
    v += subject_detail::kBlinkWeight[c] * bg.blink;
    if (bg.muscle_on) {
      const double e = noise_rng.normal();  // differenced white: most power above 60 Hz
      v += subject_detail::kMuscleWeight[c] * bg.muscle_env * (e - muscle_prev[c]) / std::numbers::sqrt2;
      muscle_prev[c] = e;
    }
    out[c] = static_cast<float>(v);
  }
  ++n;
}

VirtualSubject::VirtualSubject(VirtualSubjectConfig config, std::shared_ptr<GazePolicy> gaze,
                               const Clock& clock)
    : clock_(clock), t0_s_(clock.now_s()) {
  validate(config.subject);
  subject_detail::validate_display(config.display);
  require_within("srate_hz", config.srate_hz, 64.0, 100000.0);
  require_within<std::int64_t>("chunk_samples", config.chunk_samples, 1, 1 << 20);
  require(!config.stimuli.empty(), "stimuli", "an empty list", "at least one stimulus");
  for (std::size_t i = 0; i < config.stimuli.size(); ++i) {
    const auto& s = config.stimuli[i];
    require(s.freq_hz > 0 && s.freq_hz < config.srate_hz / 2, "stimuli[" + std::to_string(i) + "].freq_hz",
            to_text(s.freq_hz), "(0, srate_hz / 2)");
    require_within("stimuli[" + std::to_string(i) + "].luminance", s.luminance, 0.0, 255.0);
  }
  require(config.subject.alpha_hz < config.srate_hz / 2, "alpha_hz", to_text(config.subject.alpha_hz),
          "below srate_hz / 2");
  require(3 * config.subject.mains_hz < config.srate_hz / 2, "mains_hz", to_text(config.subject.mains_hz),
          "3 × mains_hz below srate_hz / 2 (the model has a third harmonic)");
  info_.name = "virtual-subject";
  info_.srate_hz = config.srate_hz;
  info_.channel_names = virtual_channel_names();
  impl_ = std::make_unique<Impl>(std::move(config), std::move(gaze));
}

VirtualSubject::~VirtualSubject() = default;

Chunk VirtualSubject::generate(std::int64_t n_samples) {
  require_within<std::int64_t>("n_samples", n_samples, 0, std::int64_t{1} << 32);
  Chunk c;
  c.first_sample = impl_->n;
  c.data.resize(kChannels, n_samples);
  for (std::int64_t i = 0; i < n_samples; ++i) impl_->step(c.data.col(i).data());
  c.events.swap(impl_->pending_events);
  c.timestamp_s = t0_s_ + static_cast<double>(c.end_sample()) / impl_->fs;
  return c;
}

std::optional<Chunk> VirtualSubject::read(std::int64_t max_samples) {
  require_positive("max_samples", max_samples);
  const auto acquired =
      static_cast<std::int64_t>(std::floor((clock_.now_s() - t0_s_) * impl_->fs + 1e-9));
  const std::int64_t due = acquired - impl_->n;
  const std::int64_t block = impl_->cfg.chunk_samples;
  const std::int64_t n = std::min(block, max_samples);  // one amplifier block per read
  if (due < n) return std::nullopt;
  return generate(n);
}

std::int64_t VirtualSubject::next_sample() const { return impl_->n; }
const VirtualSubjectConfig& VirtualSubject::config() const { return impl_->cfg; }

}  // namespace reach::eeg
