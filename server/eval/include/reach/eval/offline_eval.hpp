#pragma once
// Offline evaluation of SSVEP decoders on the continuous real-EEG data set
// (shared/data/ssvep-exo-kalunga2016): pre-process each session, cut one window per trial
// relative to the cue or the Label marker, decode, count per subject.
// Training-free methods score every trial; trained ones use leave-one-session-out folds
// within each subject.
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "reach/core/fbcca.hpp"
#include "reach/core/filter.hpp"

namespace reach::eval {

enum class Method { cca, fbcca, trca, etrca };
enum class OffsetFrom { cue, label };
enum class Filtering { zero_phase, causal };
enum class FrequencySet { nominal, measured };
enum class FilterScope { session, epoch };  // filter the continuous session, or each window

Method parse_method(const std::string& s);  // "cca" | "fbcca" | "trca" | "etrca"
OffsetFrom parse_offset_from(const std::string& s);
Filtering parse_filtering(const std::string& s);  // "zero-phase" | "causal"
FrequencySet parse_frequency_set(const std::string& s);
FilterScope parse_filter_scope(const std::string& s);  // "session" | "epoch"
std::string to_string(Method m);
std::string to_string(OffsetFrom o);
std::string to_string(Filtering f);
std::string to_string(FrequencySet f);
std::string to_string(FilterScope f);

struct BandSpec {     // "LO-HI[:ORDER]"
  double low_hz = 0, high_hz = 0;
  int order = 4;
};
struct CutoffSpec {   // "HZ[:ORDER]"
  double hz = 0;
  int order = 4;
};
struct NotchSpec {    // "HZ[:Q]"
  double hz = 50;
  double q = 35;
};
// Parsers of the command-line forms; "off" gives std::nullopt. Throw InvalidArgument naming
// the option and the text.
std::optional<BandSpec> parse_band(const std::string& option, const std::string& text);
std::optional<CutoffSpec> parse_cutoff(const std::string& option, const std::string& text);
std::optional<NotchSpec> parse_notch(const std::string& option, const std::string& text);

// A MATLAB 4-D epoch tensor as the data set (e.g. the Tsinghua benchmark: one file per
// subject, `data` of channels × samples × targets × blocks at 250 Hz, stimulation from
// sample 125). Its epochs are filtered one by one; trained methods leave one block out.
struct MatInput {
  std::string variable = "data";
  std::string axes = "channels,samples,targets,blocks";
  std::vector<double> frequencies_hz;  // one per target
  double srate_hz = 0;
  long onset_sample = 0;               // stimulation onset within each stored epoch
  std::vector<int> channels;           // 1-based channel numbers to keep (empty: all)
};

struct EvalOptions {
  std::filesystem::path dataset;          // folder with sessions.csv, or a .mat file (see mat)
  std::vector<std::string> subjects;      // empty: all
  Method method = Method::cca;
  double window_s = 2.0;                  // window length
  double offset_s = 2.0;                  // window start after the reference marker
  OffsetFrom offset_from = OffsetFrom::cue;
  int n_harmonics = 5;                    // sin/cos pairs: fundamental + (n − 1) harmonics
  bool allow_aliased_harmonics = false;   // references past Nyquist (Lin 2007 at 256 Hz)
  FrequencySet frequencies = FrequencySet::nominal;
  std::vector<std::string> classes{"13Hz", "17Hz", "21Hz"};  // trial labels, class index order
  std::optional<BandSpec> bandpass = BandSpec{6.0, 90.0, 4};
  std::optional<CutoffSpec> highpass;
  std::optional<NotchSpec> notch = NotchSpec{};
  Filtering filtering = Filtering::zero_phase;
  FilterScope filter_scope = FilterScope::session;
  bool drop_duplicates = false;           // leave out sessions flagged as duplicate data
  core::FilterBankParams filter_bank{};   // FBCCA / FB-TRCA sub-bands
  MatInput mat{};                         // how to read `dataset` when it is a .mat file
  int threads = 0;                        // 0: one per core
  // Called after each subject (from worker threads, one call at a time).
  std::function<void(int done, int total, const std::string& subject)> progress;
};

// The authors' CCA protocol of the data set's published results (its README: Lin 2007):
// 3 classes, 4 s from Label + 2 s, fundamental + 6 harmonics, 10th-order 12 Hz high-pass,
// 50 Hz notch, each window filtered on its own (filtfilt per epoch, as cca_Lin2007.m),
// measured LED frequencies, all sessions pooled.
EvalOptions lin2007_protocol(std::filesystem::path dataset);
// Plain CCA of the README's table: 5 harmonics, 4th-order 6–90 Hz band-pass + 50 Hz notch,
// zero-phase, nominal frequencies, windows from the cue.
EvalOptions plain_protocol(std::filesystem::path dataset);

struct SubjectResult {
  std::string subject;
  int n = 0;        // trials scored
  int correct = 0;
  double accuracy = 0;
  double itr_bits_per_min = 0;  // Wolpaw, T = window_s
  std::vector<std::vector<int>> confusion;  // [true][predicted]
};

struct EvalResult {
  EvalOptions options;
  std::vector<double> frequencies_hz;  // per class, as used (mean measured if measured)
  std::vector<SubjectResult> subjects;
  double mean_accuracy = 0;
  double mean_itr_bits_per_min = 0;
  int skipped_trials = 0;  // windows that fell outside their recording
  bool subject_is_file = false;  // a .mat data set: its one subject is named by the file
};

EvalResult evaluate(const EvalOptions& options);

// {"method": "...", "window_s": 4.0, "subjects": [{"subject": "01", "n": 48, "correct": 44,
//  "accuracy": 0.9167, "itr_bits_per_min": 16.3}], "mean_accuracy": 0.87, ...}
std::string to_json(const EvalResult& result, int indent = -1);
std::string to_table(const EvalResult& result);

// The pre-processing cascade the options describe (band-pass, high-pass, notch), or empty.
core::Sos preprocessing_sos(const EvalOptions& options, double srate_hz);

}  // namespace reach::eval
