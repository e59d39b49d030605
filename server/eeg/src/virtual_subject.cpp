#include "reach/eeg/virtual_subject.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "reach/core/errors.hpp"

namespace reach::eeg {

using reach::detail::to_text;

// ---- randomness ------------------------------------------------------------------------------
std::uint64_t splitmix64(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

Rng::Rng(std::uint64_t seed) {
  for (auto& w : s_) w = splitmix64(seed);
}

std::uint64_t Rng::next_u64() {
  const auto rotl = [](std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); };
  const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
  const std::uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = rotl(s_[3], 45);
  return result;
}

double Rng::uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }
double Rng::uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }

double Rng::normal() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  double u, v, s;
  do {
    u = 2.0 * uniform() - 1.0;
    v = 2.0 * uniform() - 1.0;
    s = u * u + v * v;
  } while (s >= 1.0 || s == 0.0);
  const double k = std::sqrt(-2.0 * std::log(s) / s);
  spare_ = v * k;
  has_spare_ = true;
  return u * k;
}

double Rng::exponential(double mean) {
  require_positive("mean", mean);
  return -mean * std::log(1.0 - uniform());  // 1 − u in (0, 1]
}

// ---- screen ----------------------------------------------------------------------------------
const std::vector<Stimulus>& paper_stimuli() {
  static const std::vector<Stimulus> s = {
      {"up_high", 7.0, 255.0, 1, true},     {"up_low", 7.0, 180.0, 1, false},
      {"right_high", 8.0, 255.0, 2, true},  {"right_low", 8.0, 180.0, 2, false},
      {"down_high", 9.0, 255.0, 3, true},   {"down_low", 9.0, 180.0, 3, false},
      {"left_high", 12.0, 255.0, 4, true},  {"left_low", 12.0, 180.0, 4, false},
  };
  return s;
}

namespace {

bool vsync_dropped(const DisplayModel& d, std::int64_t k) {
  if (std::binary_search(d.dropped_frames.begin(), d.dropped_frames.end(), k)) return true;
  if (d.drop_probability <= 0.0) return false;
  std::uint64_t h = d.drop_seed ^ (static_cast<std::uint64_t>(k) * 0xD1B54A32D192ED03ull);
  const double u = static_cast<double>(splitmix64(h) >> 11) * 0x1.0p-53;
  return u < d.drop_probability;
}

void validate_display(const DisplayModel& d) {
  require_within("display.refresh_hz", d.refresh_hz, 1.0, 1000.0);
  require_within("display.assumed_refresh_hz", d.assumed_refresh_hz, 1.0, 1000.0);
  require_within("display.drop_probability", d.drop_probability, 0.0, 0.9);
  require(std::is_sorted(d.dropped_frames.begin(), d.dropped_frames.end()),
          "display.dropped_frames", "an unsorted list", "vsync indices in increasing order");
}

}  // namespace

std::int64_t shown_frame(const DisplayModel& display, std::int64_t vsync) {
  std::int64_t k = vsync;
  while (k > 0 && vsync_dropped(display, k)) --k;  // the previous image is held
  return k;
}

double shown_luminance(const DisplayModel& display, const Stimulus& s, std::int64_t vsync) {
  const auto i = static_cast<double>(shown_frame(display, vsync));
  // sin(2π f i / R), the phase reduced exactly first so long runs keep full precision.
  const double cycles = std::fmod(s.freq_hz * i, display.assumed_refresh_hz) / display.assumed_refresh_hz;
  return s.luminance * (1.0 + std::sin(2.0 * std::numbers::pi * cycles)) / 2.0;
}

// ---- subject ---------------------------------------------------------------------------------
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

// ---- gaze policies ---------------------------------------------------------------------------
ScriptedGaze::ScriptedGaze(std::vector<Segment> schedule, int n_stimuli) : schedule_(std::move(schedule)) {
  for (std::size_t i = 0; i < schedule_.size(); ++i) {
    const auto& s = schedule_[i];
    require(std::isfinite(s.start_s), "schedule[" + std::to_string(i) + "].start_s", to_text(s.start_s),
            "a finite time");
    require(i == 0 || s.start_s > schedule_[i - 1].start_s, "schedule[" + std::to_string(i) + "].start_s",
            to_text(s.start_s), "strictly after the previous segment's start");
    require(s.stimulus == kNoGaze || (s.stimulus >= 0 && s.stimulus < n_stimuli),
            "schedule[" + std::to_string(i) + "].stimulus", std::to_string(s.stimulus),
            "kNoGaze (-1) or 0.." + std::to_string(n_stimuli - 1));
  }
}

int ScriptedGaze::gaze(double t_s) {
  while (next_ < schedule_.size() && schedule_[next_].start_s <= t_s) current_ = schedule_[next_++].stimulus;
  return current_;
}

void ExternalGaze::set(int stimulus) {
  require(stimulus == kNoGaze || (stimulus >= 0 && stimulus < n_stimuli_), "stimulus",
          std::to_string(stimulus), "kNoGaze (-1) or 0.." + std::to_string(n_stimuli_ - 1));
  current_.store(stimulus, std::memory_order_release);
}

const char* to_string(GazePath path) { return path == GazePath::axis_runs ? "axis_runs" : "larger_error"; }

GazePath gaze_path_from_string(const std::string& name) {
  if (name == "axis_runs") return GazePath::axis_runs;
  if (name == "larger_error") return GazePath::larger_error;
  throw InvalidArgument("gaze_path", "'" + name + "'", "axis_runs | larger_error");
}

TaskGaze::TaskGaze(Params params) : params_(params) {
  require_within("reaction_time_s", params.reaction_time_s, 0.0, 10.0);
  require_within("gaze_switch_s", params.gaze_switch_s, 0.0, 10.0);
  require_within("near_threshold_px", params.near_threshold_px, 0.0, 10000.0);
  require_within("axis_tolerance_px", params.axis_tolerance_px, 0.0, 10000.0);
}

TaskGaze::Params TaskGaze::from(const SubjectParams& p) {
  Params out;
  out.reaction_time_s = p.reaction_time_s;
  out.gaze_switch_s = p.gaze_switch_s;
  out.near_threshold_px = p.near_threshold_px;
  return out;
}

namespace {
// The stimulus of a direction: classes 1 up, 2 right, 3 down, 4 left; the dim one when near.
int stimulus_of(bool horizontal, double dx, double dy, bool near) {
  const int cls = horizontal ? (dx >= 0 ? 2 : 4) : (dy > 0 ? 3 : 1);  // y down: dy > 0 is below
  return 2 * (cls - 1) + (near ? 1 : 0);
}
}  // namespace

int TaskGaze::choose(ScreenPoint cursor, ScreenPoint target, double near_threshold_px, bool dim_stimuli) {
  const double dx = target.x_px - cursor.x_px;
  const double dy = target.y_px - cursor.y_px;
  const bool near = dim_stimuli && std::hypot(dx, dy) < near_threshold_px;
  return stimulus_of(std::abs(dx) >= std::abs(dy), dx, dy, near);
}

int TaskGaze::decide() {
  if (params_.path == GazePath::larger_error)
    return choose(cursor_, target_, params_.near_threshold_px, params_.dim_stimuli);
  const double dx = target_.x_px - cursor_.x_px, dy = target_.y_px - cursor_.y_px;
  const double tol = params_.axis_tolerance_px;
  const bool new_target = !in_run_ || target_.x_px != run_target_.x_px || target_.y_px != run_target_.y_px;
  if (new_target) {
    run_horizontal_ = std::abs(dx) >= std::abs(dy);
    run_target_ = target_;
    in_run_ = true;
  }
  const double along = run_horizontal_ ? std::abs(dx) : std::abs(dy);
  const double across = run_horizontal_ ? std::abs(dy) : std::abs(dx);
  // This run is done: turn to the other axis if it still has an error; with both done (the
  // cursor on the target) the eyes stay where they are.
  if (along <= tol && across > tol) run_horizontal_ = !run_horizontal_;
  const bool near = params_.dim_stimuli && std::hypot(dx, dy) < params_.near_threshold_px;
  return stimulus_of(run_horizontal_, dx, dy, near);
}

void TaskGaze::set_task(ScreenPoint cursor, ScreenPoint target) {
  require(std::isfinite(cursor.x_px) && std::isfinite(cursor.y_px), "cursor",
          to_text(cursor.x_px) + ", " + to_text(cursor.y_px), "finite pixel coordinates");
  require(std::isfinite(target.x_px) && std::isfinite(target.y_px), "target",
          to_text(target.x_px) + ", " + to_text(target.y_px), "finite pixel coordinates");
  std::lock_guard lock(mutex_);
  has_task_ = true;
  cursor_ = cursor;
  target_ = target;
  version_.fetch_add(1, std::memory_order_release);
}

void TaskGaze::clear_task() {
  std::lock_guard lock(mutex_);
  has_task_ = false;
  in_run_ = false;
  version_.fetch_add(1, std::memory_order_release);
}

int TaskGaze::gaze(double t_s) {
  // The lock is taken only when the task changed since the last call.
  if (const auto v = version_.load(std::memory_order_acquire); v != seen_version_) {
    std::lock_guard lock(mutex_);
    seen_version_ = version_.load(std::memory_order_relaxed);
    desired_ = has_task_ ? decide() : kNoGaze;
    const int heading = planned_ ? next_ : current_;
    if (desired_ != heading) {
      if (desired_ == current_) {
        planned_ = false;  // changed its mind before moving the eyes
      } else {
        next_ = desired_;
        if (!planned_) move_at_s_ = t_s + params_.reaction_time_s;
        planned_ = true;
      }
    }
  }
  if (planned_ && t_s >= move_at_s_) {
    if (t_s < move_at_s_ + params_.gaze_switch_s) return kNoGaze;  // in the saccade
    current_ = next_;
    planned_ = false;
  }
  return current_;
}

// ---- generator -------------------------------------------------------------------------------
namespace {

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
constexpr std::array<std::array<double, 2>, kChannels> kPos = {{
    {0.0, 0.0}, {-2.8, -2.8}, {0.0, -3.0}, {2.8, -2.8}, {-5.5, -3.5},
    {-2.5, -5.8}, {0.0, -6.2}, {2.5, -5.8}, {5.5, -3.5}}};
constexpr ChannelArray kBlinkWeight = {1.0, 0.6, 0.65, 0.6, 0.4, 0.3, 0.3, 0.3, 0.4};
constexpr ChannelArray kMuscleWeight = {0.2, 0.3, 0.2, 0.3, 1.0, 0.5, 0.3, 0.5, 1.0};

// 1/f shaping: first-order pole/zero pairs, poles log-spaced ×4, each zero one octave above
// its pole, which gives −10 dB/decade between about 0.6 and 150 Hz.
constexpr int kPinkSections = 5;
constexpr std::array<double, kPinkSections> kPinkPoleHz = {0.4, 1.6, 6.4, 25.6, 102.4};

}  // namespace

struct VirtualSubject::Impl {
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

  Impl(VirtualSubjectConfig c, std::shared_ptr<GazePolicy> p)
      : cfg(std::move(c)), policy(std::move(p)), fs(cfg.srate_hz),
        lapse_rng(cfg.noise_seed ^ 0x1A95E000ull), noise_rng(cfg.noise_seed),
        event_rng(cfg.noise_seed ^ 0xA27EFAC7ull), gain_rng(cfg.noise_seed ^ 0x55E7A1E5ull) {
    const SubjectParams& sp = cfg.subject;
    delay = std::llround(sp.latency_s * fs);
    history.assign(static_cast<std::size_t>(delay + 1), Seen{});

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

    gain_a = std::exp(-2.0 * std::numbers::pi * sp.ssvep_modulation_hz / fs);
    gain_b = std::sqrt(1.0 - gain_a * gain_a);
    gain_s = gain_rng.normal();  // start in the process's stationary distribution

    mains_rot.init(sp.mains_hz, fs);

    if (cfg.artefacts && sp.blink_rate_hz > 0)
      next_blink = std::llround(event_rng.exponential(1.0 / sp.blink_rate_hz) * fs);
    if (cfg.artefacts && sp.muscle_rate_hz > 0)
      next_muscle = std::llround(event_rng.exponential(1.0 / sp.muscle_rate_hz) * fs);
    if (cfg.lapses && sp.lapse_rate_hz > 0)
      next_lapse = std::llround(lapse_rng.exponential(1.0 / sp.lapse_rate_hz) * fs);
  }

  static double sq(double x) { return x * x; }

  double pink_step(std::array<double, 2 * kPinkSections>& st, double x) const {
    for (int k = 0; k < kPinkSections; ++k) {
      // y = x − z·x[−1] + p·y[−1]
      const double y = x - pink_z[k] * st[2 * k] + pink_p[k] * st[2 * k + 1];
      st[2 * k] = x;
      st[2 * k + 1] = y;
      x = y;
    }
    return x;
  }

  void event(std::int64_t sample, int code, std::int64_t dur, std::string label) {
    pending_events.push_back(Event{sample, code, dur, std::move(label)});
  }

  void refresh_frame(std::int64_t vsync) {
    cached_vsync = vsync;
    for (std::size_t s = 0; s < stims.size(); ++s)
      stims[s].lum = shown_luminance(cfg.display, cfg.stimuli[s], vsync);
  }

  // One sample of all channels into out[0..8].
  void step(float* out) {
    const SubjectParams& sp = cfg.subject;
    const double t = static_cast<double>(n) / fs;

    // eyes and attention now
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
    const Seen seen = n >= delay ? history[static_cast<std::size_t>(n - delay) % hsize] : Seen{};

    // SSVEP: what the cortex saw `delay` samples ago
    Cplx resp{};
    if (cfg.ssvep) {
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
    } else {
      for (auto& st : stims) st.rot.at(n);
    }

    // background
    std::array<double, kChannels> pink{};
    if (cfg.pink) {
      for (int c = 0; c < kChannels; ++c) pink[c] = pink_step(pink_state[c], noise_rng.normal());
    }
    double alpha = 0.0;
    if (cfg.alpha) {
      const double y = alpha_a1 * alpha_y1 + alpha_a2 * alpha_y2 + noise_rng.normal();
      alpha_y2 = alpha_y1;
      alpha_y1 = y;
      env_s = env_a * env_s + env_b * noise_rng.normal();
      const double m = sp.alpha_modulation;
      alpha = sp.alpha_uv * alpha_scale * y * std::exp(m * env_s - m * m);
    }
    const Cplx mz = mains_rot.at(n);
    double mains = 0.0;
    if (cfg.mains) {
      const Cplx m3 = mul(mul(mz, mz), mz);
      mains = sp.mains_uv * (mz.im + 0.2 * m3.re);
    }

    if (next_blink >= 0 && n == next_blink) {
      blink_start = n;
      blink_len = std::llround(event_rng.uniform(0.25, 0.4) * fs);
      blink_amp = sp.blink_uv * event_rng.uniform(0.7, 1.3);
      event(n, kBlinkEvent, blink_len, "blink");
      next_blink = n + blink_len + std::llround(event_rng.exponential(1.0 / sp.blink_rate_hz) * fs);
    }
    double blink = 0.0;
    if (blink_start >= 0 && n < blink_start + blink_len) {
      const double sv = std::sin(std::numbers::pi * static_cast<double>(n - blink_start) /
                                 static_cast<double>(blink_len));
      blink = blink_amp * sv * sv;
    }
    if (next_muscle >= 0 && n == next_muscle) {
      muscle_start = n;
      muscle_len = std::llround(event_rng.uniform(0.3, 1.0) * fs);
      event(n, kMuscleEvent, muscle_len, "muscle");
      next_muscle = n + muscle_len + std::llround(event_rng.exponential(1.0 / sp.muscle_rate_hz) * fs);
    }
    const bool muscle_on = muscle_start >= 0 && n < muscle_start + muscle_len;
    double muscle_env = 0.0;
    if (muscle_on) {
      const double sv = std::sin(std::numbers::pi * static_cast<double>(n - muscle_start) /
                                 static_cast<double>(muscle_len));
      muscle_env = sp.muscle_uv * sv * std::numbers::sqrt2;  // unit RMS over the burst
    }

    for (int c = 0; c < kChannels; ++c) {
      double v = ssvep_cos[c] * resp.re - ssvep_sin[c] * resp.im;
      if (cfg.pink) {
        double p = 0.0;
        for (int j = 0; j <= c; ++j) p += pink_mix(c, j) * pink[j];
        v += pink_scale * p;
      }
      v += sp.alpha_weight[c] * alpha;
      v += sp.mains_weight[c] * mains;
      if (cfg.sensor) v += sp.sensor_uv * noise_rng.normal();
      v += kBlinkWeight[c] * blink;
      if (muscle_on) {
        const double e = noise_rng.normal();  // differenced white: most power above 60 Hz
        v += kMuscleWeight[c] * muscle_env * (e - muscle_prev[c]) / std::numbers::sqrt2;
        muscle_prev[c] = e;
      }
      out[c] = static_cast<float>(v);
    }
    ++n;
  }
};

VirtualSubject::VirtualSubject(VirtualSubjectConfig config, std::shared_ptr<GazePolicy> gaze,
                               const Clock& clock)
    : clock_(clock), t0_s_(clock.now_s()) {
  validate(config.subject);
  validate_display(config.display);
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
