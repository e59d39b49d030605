#pragma once
// The virtual subject: a model of a person looking at the stimulation screen, and
// the reference implementation of reach::eeg::Source (server/eeg/SOURCES.md).
//
// EEG, 9 channels at 512 Hz, in µV, bit-for-bit reproducible for a seed:
//   SSVEP  — driven by the luminance the display actually shows of the gazed stimulus
//            (L_i = B_max · (1 + sin(2π f i / R)) / 2, sampled at the display's refresh,
//            dropped frames held); the cortex follows its fundamental (3-stage build-up),
//            answers at f and harmonics with
//            decaying amplitudes and per-subject phases, latency_s after the eyes land on it,
//            with an amplitude of weight · contrast^γ (γ set by brightness_ratio), spatially
//            weighted (Oz/O1/O2 > Pz), times a slow log-normal gain (attention and arousal
//            wax and wane; ssvep_modulation). The frame hold itself delays the shown sinusoid
//            by half a frame, so the apparent (phase-slope) latency is latency_s + 1/(2·refresh_hz).
//   background — spatially correlated 1/f noise, alpha that waxes and wanes, mains, sensor
//            noise, blinks and muscle bursts (Poisson), attention lapses.
#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "reach/eeg/source.hpp"

namespace reach::eeg {

// ---------------------------------------------------------------------------------------------
// Reproducible randomness (own generators: std:: distributions differ between libraries).
// ---------------------------------------------------------------------------------------------
std::uint64_t splitmix64(std::uint64_t& state);  // advances state, returns the next output

class Rng {  // xoshiro256** seeded through splitmix64
public:
  explicit Rng(std::uint64_t seed);
  std::uint64_t next_u64();
  double uniform();                        // [0, 1), 53 bits
  double uniform(double lo, double hi);    // [lo, hi)
  double normal();                         // N(0, 1), Marsaglia polar method (sqrt, log only)
  double exponential(double mean);         // mean > 0

private:
  std::array<std::uint64_t, 4> s_{};
  double spare_ = 0.0;
  bool has_spare_ = false;
};

// ---------------------------------------------------------------------------------------------
// The stimulation screen.
// ---------------------------------------------------------------------------------------------
struct Stimulus {
  std::string name;      // "up_high"
  double freq_hz = 0.0;  // nominal frequency f_i of L_i
  double luminance = 0;  // B_max, 0..255
  int cls = 0;           // 1 up, 2 right, 3 down, 4 left (the decoder's classes)
  bool high = true;      // the brighter of its pair
};

// The paper's screen, index 2·(cls−1) + (high ? 0 : 1): up 7 Hz, right 8 Hz, down 9 Hz,
// left 12 Hz, each at 255 then 180.
const std::vector<Stimulus>& paper_stimuli();
inline constexpr int kNoGaze = -1;
inline constexpr int kUpHigh = 0, kUpLow = 1, kRightHigh = 2, kRightLow = 3, kDownHigh = 4,
                     kDownLow = 5, kLeftHigh = 6, kLeftLow = 7;

struct DisplayModel {
  double refresh_hz = 60.0;          // vsync rate of the physical display (e.g. 59.94)
  double assumed_refresh_hz = 60.0;  // R that the stimulus program puts in L_i = f(i / R)
  double drop_probability = 0.0;     // each vsync independently dropped (frame held), [0, 1)
  std::vector<std::int64_t> dropped_frames;  // explicit vsync indices that are dropped
  std::uint64_t drop_seed = 1;
};

// The frame shown at vsync k: on a dropped vsync the previous image stays (time-based
// animation: the next shown frame is the one for its own vsync). Then the luminance of
// stimulus s on that frame, L_i = B_max · (1 + sin(2π f i / R)) / 2.
std::int64_t shown_frame(const DisplayModel& display, std::int64_t vsync);
double shown_luminance(const DisplayModel& display, const Stimulus& s, std::int64_t vsync);

// ---------------------------------------------------------------------------------------------
// One subject. Channel order: kChannelNames.
// ---------------------------------------------------------------------------------------------
inline constexpr int kChannels = 9;
const std::vector<std::string>& virtual_channel_names();  // Pz, PO3, POz, PO4, PO7, O1, Oz, O2, PO8
using ChannelArray = std::array<double, kChannels>;

struct SubjectParams {
  // SSVEP
  double ssvep_uv = 2.85;          // fundamental amplitude (weight 1 channel) for contrast 1
  int n_harmonics = 4;             // f, 2f, … (those below Nyquist)
  double harmonic_decay = 0.5;     // amplitude of harmonic h = ssvep_uv · decay^(h−1)
  std::vector<double> harmonic_phase_rad = {0.0, 1.0, 2.0, 3.0};  // n_harmonics
  double brightness_ratio = 1.42;   // SSVEP amplitude at luminance 255 / at 180, >= 1
  double latency_s = 0.14;         // visual latency (rounded to the sample period)
  double buildup_s = 0.05;         // time constant of each of the 3 build-up stages
  // The SSVEP's slow gain (attention, arousal wax and wane): log-normal, E[gain²] = 1, so a
  // bright response varies more in µV than a dim one. Chosen before looking at any result;
  // without it the virtual cohort's dim responses overlap the bright ones' mean d.
  double ssvep_modulation = 0.3;     // log-sd of the gain; 0: none
  double ssvep_modulation_hz = 0.2;  // corner of its process (time constant 0.8 s)
  double peripheral_gain = 0.0;    // response to a stimulus not gazed at, relative
  ChannelArray ssvep_weight = {0.35, 0.6, 0.7, 0.6, 0.55, 0.9, 1.0, 0.9, 0.55};
  ChannelArray ssvep_phase_rad = {};  // small per-channel phase offsets
  // background
  double pink_uv = 3.0;            // RMS of the 1/f noise per channel
  double spatial_corr_cm = 20.0;   // correlation exp(−distance / this) between electrodes
                                   // (high: much of it is common to the earlobe reference)
  double alpha_uv = 5.0;           // RMS of the alpha rhythm at weight 1
  double alpha_hz = 10.0;
  double alpha_bandwidth_hz = 1.5;
  double alpha_modulation = 0.5;   // depth of the slow (log-normal) waxing and waning
  ChannelArray alpha_weight = {0.8, 0.9, 1.0, 0.9, 0.7, 0.85, 0.9, 0.85, 0.7};
  double mains_uv = 1.5;           // 50 Hz amplitude at weight 1
  double mains_hz = 50.0;
  ChannelArray mains_weight = {1, 1, 1, 1, 1, 1, 1, 1, 1};
  double sensor_uv = 0.8;          // white noise RMS per channel
  double blink_rate_hz = 0.15;
  double blink_uv = 25.0;          // peak at Pz, smaller further back
  double muscle_rate_hz = 0.02;
  double muscle_uv = 6.0;          // RMS of a burst at weight 1 (PO7/PO8)
  // attention
  double lapse_rate_hz = 0.02;     // lapses per second (Poisson)
  double lapse_duration_s = 1.0;
  double lapse_gain = 0.2;         // SSVEP gain during a lapse
  // behaviour in the task (TaskGaze)
  double reaction_time_s = 0.35;
  double gaze_switch_s = 0.08;     // saccade: gaze on nothing meanwhile
  double near_threshold_px = 120;  // closer than this to the target: the dim stimulus
};

// Throws InvalidArgument naming the first field out of range.
void validate(const SubjectParams& p);

// The cohort: subject_seed → a subject drawn around `base`. Every spread is explicit. The base
// ssvep_uv (2.85) and brightness_ratio (1.42) were tuned so that subjects 1–10 through the
// project's own calibration (`reach cohort`, 1 s windows, causal epochs) give a mean 4-class
// CCA accuracy of 90.4 % and brightness accuracy of 69.5 % (paper: 90.5 %, 69.1 %); a test
// holds the bands.
struct CohortSpec {
  SubjectParams base;
  double ssvep_uv_log_sd = 0.25;       // ssvep_uv = base · exp(N(0, sd))  (the SNR)
  double brightness_ratio_sd = 0.12;   // base + N(0, sd), at least 1.02
  double alpha_uv_log_sd = 0.35;
  double alpha_hz_sd = 0.6;
  double lapse_rate_log_sd = 0.6;
  double harmonic_decay_sd = 0.08;
  double weight_jitter = 0.1;          // relative, per channel
  double channel_phase_sd_rad = 0.2;
  double reaction_time_sd_s = 0.06;
  double near_threshold_sd_px = 25;
  double mains_uv_log_sd = 0.5;
};
SubjectParams cohort_subject(std::uint64_t subject_seed, const CohortSpec& spec = {});

// ---------------------------------------------------------------------------------------------
// Gaze policies. gaze(t_s) is called by the subject's generator with non-decreasing t_s.
// ---------------------------------------------------------------------------------------------
class GazePolicy {
public:
  virtual ~GazePolicy() = default;
  virtual int gaze(double t_s) = 0;  // stimulus index, or kNoGaze
};

// (a) Follows a schedule: from start_s on, the stimulus (kNoGaze: rest) until the next segment.
class ScriptedGaze final : public GazePolicy {
public:
  struct Segment {
    double start_s = 0.0;
    int stimulus = kNoGaze;
  };
  // Segments sorted by start_s (strictly increasing); before the first: kNoGaze.
  explicit ScriptedGaze(std::vector<Segment> schedule, int n_stimuli = 8);
  int gaze(double t_s) override;
  const std::vector<Segment>& schedule() const { return schedule_; }

private:
  std::vector<Segment> schedule_;
  std::size_t next_ = 0;
  int current_ = kNoGaze;
};

// (c) Gaze set from outside (e.g. the browser reports the stimulus under the mouse pointer).
class ExternalGaze final : public GazePolicy {
public:
  explicit ExternalGaze(int n_stimuli = 8) : n_stimuli_(n_stimuli) {}
  void set(int stimulus);  // thread-safe; kNoGaze or 0..n_stimuli−1
  int gaze(double) override { return current_.load(std::memory_order_acquire); }

private:
  int n_stimuli_;
  std::atomic<int> current_{kNoGaze};
};

struct ScreenPoint {
  double x_px = 0.0;  // workspace coordinates: origin top-left, x right, y down
  double y_px = 0.0;
};

// (b) The paper's task instructions: look at the stimulus that moves the cursor toward the
// target, the bright one when the centres are at least near_threshold_px apart, the dim one
// when closer (always the bright one when only bright stimuli are shown: DV and DAV). Which axis:
// - larger_error: the axis with the larger error, chosen afresh at every cursor update (near
//   the diagonal it switches almost every step);
// - axis_runs: the paper's subjects' paths (Fig. 7, 13: "initially move downward ... as it
//   turned to the horizontal"): start on the axis with the larger error and stay on it until its
//   error is within axis_tolerance_px, then turn to the other (unless that one's error is within
//   it too: then the eyes stay); a new target starts a new run.
// Reacts to a new cursor/target after reaction_time_s, then spends gaze_switch_s in a saccade
// (no stimulus).
enum class GazePath { larger_error, axis_runs };
const char* to_string(GazePath path);
GazePath gaze_path_from_string(const std::string& name);  // InvalidArgument naming "gaze_path"

class TaskGaze final : public GazePolicy {
public:
  struct Params {
    double reaction_time_s = 0.35;
    double gaze_switch_s = 0.08;
    double near_threshold_px = 120;
    GazePath path = GazePath::larger_error;
    double axis_tolerance_px = 21.2;  // axis_runs: error along an axis that counts as done
    bool dim_stimuli = true;          // false: only the bright stimuli are shown
  };
  explicit TaskGaze(Params params);
  // The subject's timing and threshold; path, tolerance and stimuli as the defaults say.
  static Params from(const SubjectParams& p);

  // The larger_error rule (paper_stimuli() indices). Ties |dx| = |dy| go to the horizontal
  // axis; dx = 0 on it counts as right.
  static int choose(ScreenPoint cursor, ScreenPoint target, double near_threshold_px, bool dim_stimuli = true);

  void set_task(ScreenPoint cursor, ScreenPoint target);  // thread-safe
  void clear_task();                                      // no target: look at nothing
  int gaze(double t_s) override;

private:
  int decide();  // under mutex_: the stimulus the instructions ask for now

  Params params_;
  std::mutex mutex_;
  std::atomic<std::uint64_t> version_{0};
  std::uint64_t seen_version_ = 0;
  bool has_task_ = false;
  ScreenPoint cursor_, target_;
  bool run_horizontal_ = true, in_run_ = false;  // axis_runs: the axis of the current run
  ScreenPoint run_target_;
  int desired_ = kNoGaze;
  int current_ = kNoGaze;
  int next_ = kNoGaze;
  bool planned_ = false;
  double move_at_s_ = 0.0;
};

// ---------------------------------------------------------------------------------------------
// The source.
// ---------------------------------------------------------------------------------------------
struct VirtualSubjectConfig {
  SubjectParams subject;
  std::uint64_t noise_seed = 1;  // background, artefacts, lapses
  DisplayModel display;
  std::vector<Stimulus> stimuli = paper_stimuli();
  double srate_hz = 512.0;
  std::int64_t chunk_samples = 32;  // read() delivers one block of this size, like an amplifier
  // Components, for tests and experiments.
  bool ssvep = true, pink = true, alpha = true, mains = true, sensor = true, artefacts = true,
       lapses = true, drift = true;  // drift: the SSVEP's slow gain (SubjectParams::ssvep_modulation)

  // Subject subject_seed of the cohort, with its own noise seed.
  static VirtualSubjectConfig for_subject(std::uint64_t subject_seed, const CohortSpec& spec = {});
};

// Event codes of the markers the virtual subject emits (ground truth for tests and logs).
inline constexpr int kGazeEventBase = 0x1000;  // + stimulus index: gaze onset (eyes on it)
inline constexpr int kGazeNoneEvent = 0x10FF;  // gaze left every stimulus
inline constexpr int kBlinkEvent = 0x1100;
inline constexpr int kMuscleEvent = 0x1101;
inline constexpr int kLapseEvent = 0x1102;

class VirtualSubject final : public Source {
public:
  // The clock starts the stream: sample n is acquired at clock time t0 + (n + 1) / srate_hz,
  // t0 = clock.now_s() at construction. The clock must outlive the subject.
  VirtualSubject(VirtualSubjectConfig config, std::shared_ptr<GazePolicy> gaze, const Clock& clock);
  ~VirtualSubject() override;
  VirtualSubject(const VirtualSubject&) = delete;
  VirtualSubject& operator=(const VirtualSubject&) = delete;

  const SourceInfo& info() const override { return info_; }
  std::optional<Chunk> read(std::int64_t max_samples) override;
  bool finished() const override { return false; }

  // The next n_samples samples at once, whatever the clock says (headless runs, tests,
  // benchmarks). Chunk boundaries never change the samples.
  Chunk generate(std::int64_t n_samples);

  std::int64_t next_sample() const;
  const VirtualSubjectConfig& config() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  SourceInfo info_;
  const Clock& clock_;
  double t0_s_;
};

}  // namespace reach::eeg
